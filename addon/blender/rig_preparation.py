"""One preparation of an armature for driving it from the performer: bake, live, render node.

The bake and the live session prepare a rig the same way, here:

1. the character read from the armature (its stored or detected bone map), put in the
   performer's reference pose (arms hanging): the solver works on that character, and a
   T- or A-pose rig's turns are taken back to its own rest by the channel plan;
2. the deform set: the deforming bones plus every bone playing a role (a metarig or a
   mocap skeleton may not mark them deforming);
3. the channel plan for the drive target (IK controls or FK bones,
   :mod:`..core.rig_channels`);
4. the solver for the retargeting method, on the performer profile and the tables.

:func:`plan_rig` does steps 1-3 (a bake reads its rig before the take whose profile the
solver needs, so that a rig it cannot key is refused first); :func:`prepare_rig` does all
four. What the preparation writes onto the armature (every pose bone's rotation mode, the
limbs' IK/FK switches) is done by :func:`use_quaternion_rotation` and
:func:`set_ik_fk_switches`, called by whoever writes the pose, when it writes it.

No UI or session state: the objects here are frozen and hold no Blender references (a
file load invalidates those), only names and arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy

from ...rigs.lucy_layout import IK_FK_PROPERTY
from ..core.bone_map import BoneMap
from ..core.character import Character
from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..core.reference_pose import ReferencePose, reference_pose
from ..core.retarget import NaiveRetargeter, Retargeter
from ..core.rig_channels import IK_CONTROLS, LIMB_CHAINS, ChannelPlan, build_channel_plan
from ..core.tables import CorrespondenceTables
from .character import character_from_armature
from .rig_pose import RigArrays, rig_arrays

ROTATION_MODE = "QUATERNION"
"""Every pose bone's rotation mode while Lucy drives it: the channels are (w, x, y, z)."""

Solver = Retargeter | NaiveRetargeter


@dataclass(frozen=True)
class RigPlan:
    """An armature read once for driving (steps 1-3 of the module docstring).

    ``arrays``: its rest geometry in pose-bone order; ``reference``: the character in the
    reference pose and each bone's turn from the rest; ``deform``: the bones whose pose
    the character decides; ``channel_plan``: what is written for each solved frame;
    ``ik_fk_controls``: the limb IK controls (of :data:`..core.rig_channels.LIMB_CHAINS`,
    in its order) the rig has, whose :data:`IK_FK_PROPERTY` the target sets."""

    arm_name: str
    arrays: RigArrays
    reference: ReferencePose
    deform: frozenset[str]
    channel_plan: ChannelPlan
    target: DriveTarget
    ik_fk_controls: tuple[str, ...]

    @property
    def character(self) -> Character:
        """The character the solver works on: the rig in the reference pose."""
        return self.reference.character

    def with_solver(
        self,
        profile: PerformerProfile,
        tables: CorrespondenceTables | None,
        method: RetargetMethod | str,
    ) -> PreparedRig:
        """This plan with the solver of ``method`` (step 4)."""
        method = RetargetMethod(method)
        return PreparedRig(self, method, make_solver(method, profile, self.character, tables))


@dataclass(frozen=True)
class PreparedRig:
    """A rig ready to drive: its :class:`RigPlan` and the solver for it. The solver carries
    the stream's state (filters, planted feet): one prepared rig per take or session."""

    rig: RigPlan
    method: RetargetMethod
    solver: Solver

    @property
    def character(self) -> Character:
        return self.rig.character

    @property
    def channel_plan(self) -> ChannelPlan:
        return self.rig.channel_plan

    @property
    def target(self) -> DriveTarget:
        return self.rig.target


def make_solver(
    method: RetargetMethod | str,
    profile: PerformerProfile,
    character: Character,
    tables: CorrespondenceTables | None,
) -> Solver:
    """The solver of ``method`` for ``character``: the correspondence tables (``tables``,
    None: the defaults for the profile and character) or the naive joint-angle copy."""
    if RetargetMethod(method) is RetargetMethod.NAIVE:
        return NaiveRetargeter(profile, character)
    return Retargeter(profile, character, tables)


def deform_set(arm_obj: bpy.types.Object, character: Character) -> frozenset[str]:
    """The deforming bones and the bones playing a role in ``character``."""
    deform = {b.name for b in arm_obj.data.bones if b.use_deform}
    deform |= {character.bone_names[i] for i in character.roles.values()}
    return frozenset(deform)


def plan_rig(
    arm_obj: bpy.types.Object,
    target: DriveTarget | str,
    bone_map: BoneMap | None = None,
) -> RigPlan:
    """Read ``arm_obj`` for driving ``target`` (steps 1-3). ``bone_map`` None: the rig's
    stored bone map, else the detected one. Raises ``core.character.CharacterError`` for a
    rig the character cannot be read from and ``core.rig_channels.ChannelPlanError`` for
    one the target cannot be keyed on (an IK drive of a rig without IK controls).
    ``target`` AUTO is resolved (:func:`resolve_target`): the plan's target is IK or FK."""
    arrays = rig_arrays(arm_obj)
    target = resolve_target(target, arrays.names)
    reference = reference_pose(character_from_armature(arm_obj, bone_map))
    character = reference.character
    deform = deform_set(arm_obj, character)
    channel_plan = build_channel_plan(
        character,
        arrays.names,
        arrays.rest,
        arrays.parents,
        set(deform),
        target,
        turns=reference.turns if reference.turned else None,
    )
    controls = tuple(c for c in LIMB_CHAINS if c in arrays.names)
    return RigPlan(arm_obj.name, arrays, reference, deform, channel_plan, target, controls)


def resolve_target(target: DriveTarget | str, names) -> DriveTarget:
    """``target`` for a rig whose bones are ``names``: AUTO is IK where the rig has every
    IK control (:data:`..core.rig_channels.IK_CONTROLS`), else FK; IK and FK are kept."""
    target = DriveTarget(target)
    if target is not DriveTarget.AUTO:
        return target
    have = set(names)
    return DriveTarget.IK if all(c in have for c in IK_CONTROLS) else DriveTarget.FK


def prepare_rig(
    arm_obj: bpy.types.Object,
    profile: PerformerProfile,
    tables: CorrespondenceTables | None,
    method: RetargetMethod | str,
    target: DriveTarget | str,
    bone_map: BoneMap | None = None,
) -> PreparedRig:
    """Read ``arm_obj`` and build its solver (all four steps; see :func:`plan_rig`)."""
    return plan_rig(arm_obj, target, bone_map).with_solver(profile, tables, method)


def use_quaternion_rotation(arm_obj: bpy.types.Object) -> None:
    """Every pose bone of ``arm_obj`` to :data:`ROTATION_MODE` (what the keys and the live
    pose write)."""
    for pose_bone in arm_obj.pose.bones:
        pose_bone.rotation_mode = ROTATION_MODE


def set_ik_fk_switches(arm_obj: bpy.types.Object, rig: RigPlan) -> None:
    """Each limb's IK/FK switch on ``arm_obj`` to the value of ``rig``'s target (a live
    pose; a bake keys the switches instead)."""
    switch = rig.target.ik_fk_switch
    for control in rig.ik_fk_controls:
        arm_obj.pose.bones[control][IK_FK_PROPERTY] = switch
