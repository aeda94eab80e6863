"""Seven sensors in, the character's pose out: the retargeting pipeline and its baseline.

:class:`Retargeter` (the paper's method and what we add):

1. sensor orientations -> segment orientations (the profile's mounting offsets); the
   chest's orientation is the waist sensor's times a filtered waist-to-neck twist, so
   noise on the neck sensor cannot swing the hands about when the performer turns
   (the paper's weakness, section 2.4): the heading comes from the waist;
2. attention points (sensor offsets removed), One Euro filtered;
3. palms relative to the neck base, feet relative to the waist, head relative to the
   neck base, each in its segment's frame, normalised (:mod:`.normalise`), mapped by the
   correspondence tables (:mod:`.tables`) and denormalised on the character;
4. contact refinement: a palm near one of the performer's own landmarks (or the other
   palm) is drawn, with a weight that fades smoothly with distance, to the same place
   relative to the character's landmark, so a touch stays a touch in any pose;
5. root: the waist moved by the leg-length ratio; spine spread between pelvis and chest;
   the neck aimed at the head table's target;
6. feet: floor-referenced height near the floor, flat and planted while the performer's
   foot is planted, never below the floor; analytic two-bone IK for legs then arms with
   continuous knee and elbow directions (:mod:`.ik`); hands and feet turn as their sensors;
7. fingers and jaw from the strain channels (:mod:`.fingers`).

:class:`NaiveRetargeter` is the baseline in the same API: joint angles found on the
performer's own body (two-bone IK with the performer's segment lengths) copied onto the
character, root scaled by the height ratio (the paper's Fig. 1).

This module is the facade. The work is in :mod:`.solver`: an immutable public
:class:`~.solver.plan.SolverPlan` built once from (profile, character, options), one
:class:`~.solver.state.SolverState` (hold, filters, planter) with ``reset()``, and two
paths reading only plan, state and tables: :mod:`.solver.batch` (numpy over N frames, the
reference) and :mod:`.solver.live` (one frame on Python floats, for the live tick).
``solve`` chooses: the live path for one frame, the batch path otherwise; ``path=``
forces either (the tests run the batch path at N = 1 too and hold the two equal). Both
keep filter and planting state between calls, so a stream may mix single frames and
batches. Units: metres, seconds, radians; quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ...common.body import SensorSamples
from .character import Character
from .normalise import AXES, EXTREMITIES, character_limb_frames, performer_limb_frames
from .profile import PerformerProfile
from .solver import batch, live
from .solver.options import (
    ELBOW_DOWN_BIAS,
    ELBOW_REFERENCE_AXIS,
    ELBOW_WHEN_HANGING,
    KNEE_REFERENCE_AXIS,
    KNEE_WHEN_HANGING,
    SIDES,
    TOUCH_LANDMARKS,
    RetargetOptions,
)
from .solver.plan import SolverPlan, build_plan
from .solver.pose import CharacterPose
from .solver.state import SolverState
from .tables import CorrespondenceTables, Row, default_tables, key_points

__all__ = [
    "ELBOW_DOWN_BIAS",
    "ELBOW_REFERENCE_AXIS",
    "ELBOW_WHEN_HANGING",
    "KNEE_REFERENCE_AXIS",
    "KNEE_WHEN_HANGING",
    "TOUCH_LANDMARKS",
    "CharacterPose",
    "NaiveRetargeter",
    "RetargetOptions",
    "Retargeter",
    "SolverPlan",
    "SolverState",
    "default_tables_for",
]

SolvePath = Literal["auto", "batch", "live"]
"""``auto``: the live path for one frame, the batch path for more."""


def _use_live(path: SolvePath, n: int, fingers: bool = True) -> bool:
    if path == "auto":
        return n == 1 and fingers  # leaving the fingers out is the batch path's
    if path == "live":
        if n != 1:
            raise ValueError(f"the live path solves one frame at a time, got {n} frames")
        if not fingers:
            raise ValueError("the live path always turns the fingers; fingers=False is batch")
        return True
    if path == "batch":
        return False
    raise ValueError(f"path must be 'auto', 'batch' or 'live', got {path!r}")


class _Solver:
    """What both solvers' facades share: the plan (read-only, shared by both paths) and
    this stream's state."""

    def __init__(self, plan: SolverPlan, state: SolverState) -> None:
        self.plan = plan
        self.state = state

    @property
    def profile(self) -> PerformerProfile:
        return self.plan.profile

    @property
    def character(self) -> Character:
        return self.plan.character

    @property
    def options(self) -> RetargetOptions:
        return self.plan.options

    def reset(self) -> None:
        """Forget filter, hold and planting state (e.g. a new take)."""
        self.state.reset()

    def add_fingers(self, pose: CharacterPose, samples) -> CharacterPose:
        """``pose`` (solved with ``fingers=False`` from ``samples``) with its finger and
        jaw rotations filled in place from the strain channels; returned. Reads only the
        plan, so a bake can do it on one thread while the next block solves on another."""
        batch.fingers(self.plan, SensorSamples.coerce(samples), pose.rotations)
        return pose


class Retargeter(_Solver):
    """The correspondence-table retargeter (see the module docstring).

    ``plan`` (read-only, shared by both paths), ``state`` (this stream's), ``tables``
    (replace them at any time: the next frame uses them)."""

    def __init__(
        self,
        profile: PerformerProfile,
        character: Character,
        tables: CorrespondenceTables | None = None,
        options: RetargetOptions | None = None,
    ) -> None:
        plan = build_plan(profile, character, options)
        super().__init__(plan, SolverState(plan))
        self.tables = tables if tables is not None else default_tables_for(profile, character)

    def solve(self, samples, path: SolvePath = "auto", fingers: bool = True) -> CharacterPose:
        """The character's pose for N frames of sensor samples (see :class:`CharacterPose`).
        ``fingers`` False (the batch path only) leaves the fingers and jaw for
        :meth:`add_fingers`."""
        frames = SensorSamples.coerce(samples)
        if _use_live(path, len(frames), fingers):
            return live.solve_tables(self.plan, self.state, self.tables, frames)
        return batch.solve_tables(self.plan, self.state, self.tables, frames, fingers)

    def performer_values(self, samples) -> np.ndarray:
        """The performer's normalised extremity values (N, 5, 3) for these samples
        (unfiltered; filter and planting state untouched): what a table row captured
        from the live performer takes as its performer value."""
        return batch.performer_values(self.plan, SensorSamples.coerce(samples))

    def character_values(self, landmark: str) -> np.ndarray:
        """The character's normalised values (5, 3) of one of its landmarks at rest (for
        every extremity: relative to the neck base for hands and head, to the waist for
        feet): what a captured row takes as its character value."""
        c = self.character
        point = c.landmark(landmark)
        relative = np.empty((5, 3))
        relative[0:2] = point - c.neck_base
        relative[2:4] = point - c.waist
        relative[4] = point - c.neck_base
        return self.plan.char_frames.normalise(relative)

    def capture_row(self, samples, table: str, landmark: str, name: str | None = None):
        """Tables with a row captured from the performer's last sample: the performer's
        current value on ``table`` paired with the character's ``landmark`` (one click in
        the UI). The solver uses the new tables from the next frame on."""
        extremity, _, axis = table.rpartition(".")
        e, a = EXTREMITIES.index(extremity), AXES.index(axis)
        performer = float(self.performer_values(samples)[-1, e, a])
        character = float(self.character_values(landmark)[e, a])
        self.tables = self.tables.with_row(table, Row(name or landmark, performer, character))
        return self.tables


class NaiveRetargeter(_Solver):
    """The baseline: the performer's own joint angles copied, root scaled by height. The
    chest turns as its sensor says (the paper's starting point: waist and neck rotations
    used as measured, section 2.4), so its state has no twist filter."""

    def __init__(
        self,
        profile: PerformerProfile,
        character: Character,
        options: RetargetOptions | None = None,
    ) -> None:
        plan = build_plan(profile, character, options)
        super().__init__(plan, SolverState(plan, filter_twist=False))

    def solve(self, samples, path: SolvePath = "auto", fingers: bool = True) -> CharacterPose:
        """The character's pose for N frames (same output as :meth:`Retargeter.solve`)."""
        frames = SensorSamples.coerce(samples)
        if _use_live(path, len(frames), fingers):
            return live.solve_naive(self.plan, self.state, frames)
        return batch.solve_naive(self.plan, self.state, frames, fingers)


def default_tables_for(profile: PerformerProfile, character: Character) -> CorrespondenceTables:
    """Default correspondence tables from a performer's calibration and the character's
    landmarks (key poses and landmark rows, see :func:`.tables.default_tables`)."""
    perf_frames = performer_limb_frames(profile)
    char_frames = character_limb_frames(character)
    perf_lm = {}
    neck_to_waist = np.array([0.0, 0.0, profile.waist_height - profile.neck_base_height])
    segment_origin = {
        "chest": np.zeros(3),
        "head": profile.offsets["head"],
        "pelvis": neck_to_waist,
    }
    for side in SIDES:
        hip = neck_to_waist + profile.offsets[f"hip.{side}"]
        segment_origin[f"thigh.{side}"] = hip
        segment_origin[f"shin.{side}"] = hip - [0, 0, profile.segments["thigh"]]
        wrist = profile.offsets[f"shoulder.{side}"] - [0, 0, profile.arm_length]
        segment_origin[f"hand.{side}"] = wrist
        segment_origin[f"foot.{side}"] = hip - [0, 0, profile.leg_length]
    for name, (seg, offset) in profile.landmarks.items():
        perf_lm[name] = segment_origin[seg] + offset
    char_lm = {
        name: character.landmark(name) - character.neck_base for name in character.landmark_names
    }
    c = character
    perf_points = key_points(
        perf_frames,
        np.array([profile.offsets[f"palm.{s}"] for s in SIDES]),
        perf_lm,
        (profile.segments["thigh"], profile.segments["shank"]),
    )
    char_points = key_points(
        char_frames,
        np.array([c.landmark(f"LM-palm.{s}") - c.head(f"hand.{s}") for s in SIDES]),
        char_lm,
        (c.thigh("L"), c.shank("L")),
    )
    return default_tables(perf_points, char_points, perf_frames, char_frames)
