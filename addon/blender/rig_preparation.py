"""One preparation of an armature for driving it from the performer: bake, live, render node.

The bake and the live session prepare a rig the same way, here:

1. the character read from the armature (its stored or detected bone map), put in the
   performer's reference pose (arms hanging): the solver works on that character, and a
   T- or A-pose rig's turns are taken back to its own rest by the channel plan;
2. the deform set: the deforming bones plus every bone playing a role (a metarig or a
   mocap skeleton may not mark them deforming);
3. the rig's controls (:mod:`..core.rig_controls`: Lucy's, a generated Rigify rig's, its
   own IK constraints', else its deform bones; ``auto`` resolved to IK where the set is
   full, else FK) and the channel plan for the target (:mod:`..core.rig_channels`); a
   control whose parent a constraint moves (Rigify's ``MCH-`` parents) gets the keyed
   bone that parent moves rigidly with, measured here (:func:`measure_parent_follow`);
4. the solver for the retargeting method, on the performer profile and the tables.

:func:`plan_rig` does steps 1-3 (a bake reads its rig before the take whose profile the
solver needs, so that a rig it cannot key is refused first); :func:`prepare_rig` does all
four. What the preparation writes onto the armature (every pose bone's rotation mode, the
rig's IK/FK switches) is done by :func:`use_quaternion_rotation` and
:func:`set_ik_fk_switches`, called by whoever writes the pose, when it writes it (the
measurement puts back everything it touched).

No UI or session state: the objects here are frozen and hold no Blender references (a
file load invalidates those), only names and arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import bpy
import numpy as np

from ...rigs.lucy_layout import IK_FK_PROPERTY
from ..core.bone_map import BoneMap
from ..core.character import Character
from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..core.reference_pose import ReferencePose, reference_pose
from ..core.retarget import NaiveRetargeter, Retargeter
from ..core.rig_channels import LIMB_CHAINS, ChannelPlan, build_channel_plan
from ..core.rig_controls import IKConstraint, Switch, controls_for
from ..core.tables import CorrespondenceTables
from .character import character_from_armature
from .rig_pose import RigArrays, armature_matrices, rig_arrays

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
    in its order) the rig has, whose :data:`IK_FK_PROPERTY` the target sets;
    ``switches``: every IK/FK switch the target sets (Lucy's ``ik_fk``, Rigify's
    ``IK_FK`` ..., an own IK constraint's influence); ``target``: the resolved target (IK
    or FK, never AUTO); ``unmatched``: rig parents whose motion the measurement could not
    match to a keyed bone (their children may not follow the take)."""

    arm_name: str
    arrays: RigArrays
    reference: ReferencePose
    deform: frozenset[str]
    channel_plan: ChannelPlan
    target: DriveTarget
    ik_fk_controls: tuple[str, ...]
    switches: tuple[Switch, ...] = ()
    unmatched: tuple[str, ...] = field(default=())

    @property
    def controls_kind(self) -> str:
        """Which controls are keyed: "lucy", "rigify", "ik-constraints", "deform bones"."""
        return self.channel_plan.controls_kind

    @property
    def keyed_controls(self) -> tuple[str, ...]:
        """Every bone the plan keys (location first, then rotation), each once."""
        return self.channel_plan.keyed_names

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
    """Read ``arm_obj`` for driving ``target`` (steps 1-3; "auto": the rig's own IK
    controls where it has a full set, else FK). ``bone_map`` None: the rig's stored bone
    map, else the detected one. Raises ``core.character.CharacterError`` for a rig the
    character cannot be read from and ``core.rig_channels.ChannelPlanError`` for one the
    target cannot be keyed on (an IK drive of a rig without IK controls)."""
    target = DriveTarget(target)
    arrays = rig_arrays(arm_obj)
    reference = reference_pose(character_from_armature(arm_obj, bone_map))
    character = reference.character
    deform = deform_set(arm_obj, character)
    names = arrays.names
    controls = controls_for(
        names,
        {role: character.bone_names[i] for role, i in character.roles.items()},
        {n: (names[p] if p >= 0 else None) for n, p in zip(names, arrays.parents, strict=True)},
        read_ik_constraints(arm_obj),
        IK_FK_PROPERTY,
    )
    build = partial(
        build_channel_plan,
        character,
        names,
        arrays.rest,
        arrays.parents,
        set(deform),
        target,
        turns=reference.turns if reference.turned else None,
        controls=controls,
        armature_location=arrays.armature_location,
    )
    channel_plan = build()
    unmatched: tuple[str, ...] = ()
    if channel_plan.unresolved:
        follow, unmatched = measure_parent_follow(arm_obj, channel_plan, controls.switches)
        channel_plan = build(parent_follow=follow)
    ik_fk = tuple(c for c in LIMB_CHAINS if c in names)
    return RigPlan(
        arm_obj.name,
        arrays,
        reference,
        deform,
        channel_plan,
        channel_plan.target,
        ik_fk,
        controls.switches,
        unmatched,
    )


def read_ik_constraints(arm_obj: bpy.types.Object) -> list[IKConstraint]:
    """Every IK constraint of ``arm_obj``'s pose bones that reaches for one of its own
    bones, as plain data for :func:`..core.rig_controls.controls_for`."""
    out = []
    for pose_bone in arm_obj.pose.bones:
        for c in pose_bone.constraints:
            if c.type != "IK" or c.target != arm_obj or not c.subtarget:
                continue
            pole = c.pole_subtarget if c.pole_target == arm_obj else ""
            active = c.enabled and c.influence > 0
            out.append(
                IKConstraint(pose_bone.name, c.name, c.subtarget, pole, c.chain_count, active)
            )
    return out


MATCH_TOLERANCE = 1e-4
"""Metres (and rotation-matrix elements): how close a measured parent must be to a keyed
bone's rigid motion to be taken as following it."""


def measure_parent_follow(
    arm_obj: bpy.types.Object, plan: ChannelPlan, switches: tuple[Switch, ...]
) -> tuple[dict[int, int], tuple[str, ...]]:
    """Which keyed bone each of ``plan.unresolved`` (rig parents that constraints move)
    moves rigidly with: every keyed bone posed with its own test rotation, the switches
    at ``plan.target``'s values, the rig evaluated, and each parent's armature matrix
    compared with every keyed bone's rigid motion (and with its rest: -1). Returns
    (parent -> bone or -1, names of parents that matched none, left at the best).
    Everything touched (pose channels, rotation modes, switches, the assigned action) is
    put back."""
    pose_bones = arm_obj.pose.bones
    count = len(pose_bones)
    modes = [pb.rotation_mode for pb in pose_bones]
    rotations = np.empty(count * 4, dtype=np.float32)
    locations = np.empty(count * 3, dtype=np.float32)
    pose_bones.foreach_get("rotation_quaternion", rotations)
    pose_bones.foreach_get("location", locations)
    saved = [_switch_value(arm_obj, s) for s in switches]
    anim = arm_obj.animation_data
    action = anim.action if anim else None
    slot = anim.action_slot if anim and action else None
    still = {plan.rotated[k] for k in plan.still}
    computed = [b for b in dict.fromkeys((*plan.located, *plan.rotated)) if b not in still]
    try:
        if action is not None:
            anim.action = None
        for s in switches:
            _set_switch(arm_obj, s, s.value(plan.target))
        for pb in pose_bones:
            pb.rotation_mode = "QUATERNION"
        test = rotations.reshape(-1, 4).astype(float)
        for k, b in enumerate(computed):
            axis = np.array([1.0, 0.3 + 0.37 * k, -0.5 + 0.21 * k])
            angle = 0.2 + 0.013 * k
            test[b] = (np.cos(angle / 2), *(np.sin(angle / 2) * axis / np.linalg.norm(axis)))
        for b in still:
            test[b] = (1.0, 0.0, 0.0, 0.0)
        before = armature_matrices(arm_obj)
        pose_bones.foreach_set("rotation_quaternion", test.astype(np.float32).ravel())
        arm_obj.update_tag()
        bpy.context.view_layer.update()
        posed = armature_matrices(arm_obj)
    finally:
        pose_bones.foreach_set("rotation_quaternion", rotations)
        pose_bones.foreach_set("location", locations)
        for pb, mode in zip(pose_bones, modes, strict=True):
            pb.rotation_mode = mode
        for s, value in zip(switches, saved, strict=True):
            if value is not None:
                _set_switch(arm_obj, s, value)
        if action is not None:
            anim.action = action
            if slot is not None:
                anim.action_slot = slot
        arm_obj.update_tag()
        bpy.context.view_layer.update()
    if computed and np.abs(posed[computed] - before[computed]).max() < MATCH_TOLERANCE:
        # nothing was evaluated (the armature is in no view layer being updated): say so
        # rather than match parents to a pose that never happened
        return {p: -1 for p in plan.unresolved}, tuple(plan.names[p] for p in plan.unresolved)
    return _match_parents(plan, posed, computed)


def _match_parents(plan: ChannelPlan, posed: np.ndarray, computed: list[int]):
    """:func:`measure_parent_follow`'s comparison, on the measured matrices ``posed``."""
    rest = np.zeros((len(plan.names), 4, 4))
    rest[:, :3, :3] = _matrices(plan.rest_rotations)
    rest[:, :3, 3] = plan.rest_heads
    rest[:, 3, 3] = 1.0
    follow, unmatched = {}, []
    for parent in plan.unresolved:
        best, error = -1, float(np.abs(posed[parent] - rest[parent])[:3].max())
        for source in computed:
            predicted = posed[source] @ np.linalg.inv(rest[source]) @ rest[parent]
            e = float(np.abs(posed[parent] - predicted)[:3].max())
            if e < error:
                best, error = source, e
        follow[parent] = best
        if error > MATCH_TOLERANCE:
            unmatched.append(plan.names[parent])
    return follow, tuple(unmatched)


def _matrices(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (q[:, i] for i in range(4))
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        -2,
    )


def _switch_value(arm_obj: bpy.types.Object, switch: Switch):
    pose_bone = arm_obj.pose.bones.get(switch.bone)
    if pose_bone is None:
        return None
    if switch.constraint:
        c = pose_bone.constraints.get(switch.constraint)
        return None if c is None else c.influence
    return pose_bone.get(switch.prop)


def _set_switch(arm_obj: bpy.types.Object, switch: Switch, value: float) -> None:
    """One switch to ``value`` (a bool property stays a bool, an int one an int)."""
    pose_bone = arm_obj.pose.bones[switch.bone]
    if switch.constraint:
        pose_bone.constraints[switch.constraint].influence = value
        return
    current = pose_bone.get(switch.prop)
    if isinstance(current, bool):
        value = bool(value)
    elif isinstance(current, int):
        value = round(value)
    pose_bone[switch.prop] = value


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
    """Each of ``rig``'s IK/FK switches on ``arm_obj`` to its value for the target (a live
    pose; a bake keys the switches instead)."""
    for switch in rig.switches:
        _set_switch(arm_obj, switch, switch.value(rig.target))
