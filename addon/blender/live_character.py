"""One performer bound to one armature in a live session: the rig's preparation, its
solver and channel plan, the sign continuity of its rotations, its tables in sync with
the ones the animator edits on the rig.

A studio with several performers streams all of them on one bridge stream (each frame
tagged with its performer id); the live session holds one :class:`LiveCharacter` per
binding and each reads its own performer's frames only, so a frame of performer 1 can
never move performer 0's rig. The armature is held by name and looked up on every tick
(undo and file loads invalidate Python references).
"""

from __future__ import annotations

import bpy
import numpy as np

from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..core.retarget import CharacterPose, Retargeter
from ..core.rig_channels import channels_one
from ..core.tables import CorrespondenceTables
from .rig_pose import apply_pose
from .rig_preparation import (
    PreparedRig,
    Solver,
    prepare_rig,
    set_ik_fk_switches,
    use_quaternion_rotation,
)
from .tables_editor import tables_from_armature


class LiveCharacter:
    """Performer ``performer`` (a wire performer id) driving the armature ``rig_name``
    with ``profile`` (None until calibrated, loaded or announced by the bridge); ``target``
    what to drive on this rig (None: the session's; FK for a rig without IK controls)."""

    def __init__(
        self,
        rig_name: str,
        performer: int = 0,
        profile: PerformerProfile | None = None,
        tables: CorrespondenceTables | None = None,
        target: DriveTarget | str | None = None,
    ) -> None:
        if not 0 <= performer <= 254:
            raise ValueError(f"performer {performer}: expected an id from 0 to 254")
        self.rig_name = rig_name
        self.performer = performer
        self.profile = profile
        self.target = None if target is None else DriveTarget(target)  # None: the session's
        self._tables = tables
        self.prepared: PreparedRig | None = None  # for the rig named rig_name, once read
        self._previous_rotation: np.ndarray | None = None  # the last write's, for signs
        self._tables_revision = -1
        # False on a render node whose tables come from the operator (the control
        # channel): the rig's own stored tables (single precision) never replace them.
        self.follow_rig_tables = True

    def forget_scene(self) -> None:
        """Read the rig afresh on the next tick (after undo or a file load)."""
        self.prepared = None
        self._tables_revision = -1

    @property
    def rig_tables_revision(self) -> int:
        """The rig's table edit counter (``Armature.lucy.tables_revision``) as last synced
        by :meth:`ready` (0 before: never read, or never edited)."""
        return max(self._tables_revision, 0)

    @property
    def solver(self) -> Solver | None:
        return self.prepared.solver if self.prepared is not None else None

    @property
    def tables(self) -> CorrespondenceTables | None:
        solver = self.solver
        return solver.tables if isinstance(solver, Retargeter) else self._tables

    @tables.setter
    def tables(self, tables: CorrespondenceTables) -> None:
        """Edited tables apply from the next tick on."""
        self._tables = tables
        if isinstance(self.solver, Retargeter):
            self.solver.tables = tables

    def armature(self) -> bpy.types.Object | None:
        arm_obj = bpy.data.objects.get(self.rig_name)
        return arm_obj if arm_obj is not None and arm_obj.type == "ARMATURE" else None

    def ready(self, arm_obj: bpy.types.Object, method: RetargetMethod, target: DriveTarget):
        """Prepare the solver and channel plan for ``arm_obj`` (again after a file load)
        as the bake prepares them, set the rig to be driven, and sync the edited tables."""
        target = self.target or target
        if self.prepared is None or self.prepared.rig.arm_name != arm_obj.name:
            prepared = prepare_rig(arm_obj, self.profile, self._tables, method, target)
            self.prepared = prepared
            self._previous_rotation = None
            set_ik_fk_switches(arm_obj, prepared.rig)
            use_quaternion_rotation(arm_obj)
        revision = arm_obj.data.lucy.tables_revision
        if self.follow_rig_tables and revision != self._tables_revision:
            self._tables_revision = revision
            edited = tables_from_armature(arm_obj)
            if edited is not None:
                self.tables = edited

    def reset(self) -> None:
        """Start the solver's filters and planted feet afresh (a take's first pose, or the
        frame clock jumped)."""
        self.prepared.solver.reset()
        self._previous_rotation = None

    def solve(self, sample) -> CharacterPose:
        """Solve one :class:`..live.LiveSample` with the core's one-frame path."""
        return self.prepared.solver.solve(sample.to_sensor_samples())

    def write_pose(self, arm_obj: bpy.types.Object, pose: CharacterPose) -> None:
        """One solved frame into the rig, converted with the plan the bake converts with
        (:mod:`..core.rig_channels`), signs continuous with the previous write's."""
        plan = self.prepared.channel_plan
        rotation, location = channels_one(plan, pose, self._previous_rotation)
        self._previous_rotation = rotation
        apply_pose(arm_obj, plan.rotated, rotation=rotation[0])
        apply_pose(arm_obj, plan.located, location=location[0])
