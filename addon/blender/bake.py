"""Bake a take into an ordinary, editable Blender action on the rig (and the camera).

The take streams through the core in blocks of :data:`BLOCK_FRAMES` frames (steps 1-3
per block, the solver's, filters' and quaternion signs' state carried from block to
block, so the keys are exactly those of the whole take solved at once and the memory
is bounded by a block); every channel's values fill one float32 array for the take, then
each curve is written once with ``keyframe_points.add`` + ``foreach_set`` into a slotted
action (see :mod:`.blender.action_writer`). Steps:

1. read the take (every complete frame, a crash-cut take too) and resample it by capture
   time onto the scene frame rate, bridging and reporting gaps (:mod:`.core.timeline`);
2. retarget with the correspondence tables or the naive baseline (:mod:`.core.retarget`);
3. turn the pose into pose-bone channels (:mod:`.core.rig_channels`, the same plan the
   live tick converts one frame with);
4. key either the IK controls (hand and foot targets, poles, torso; what an animator
   edits) or the FK bones, plus each limb's ``ik_fk`` switch;
5. bake the studio camera from the take's FreeD data through the lens tables;
6. store the tables, performer profile and options used on the action, so a re-bake
   after a table edit is one call.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..common import rotation_arrays as quat
from ..common.body import BODY_POINTS, STRAIN_CHANNEL_COUNT, SensorSamples
from .blender import action_writer as aw
from .blender.camera_bake import bake_camera
from .blender.character import character_from_armature
from .blender.rig_pose import rig_arrays
from .blender.tables_editor import tables_from_armature
from .core.bone_map import BoneMap
from .core.calibration import CalibrationError, calibrate_take
from .core.lens import LensCalibration
from .core.pose_space import QuaternionContinuity
from .core.profile import PerformerProfile
from .core.reference_pose import reference_pose
from .core.retarget import CharacterPose, NaiveRetargeter, Retargeter
from .core.rig_channels import LIMB_CHAINS, ChannelPlanError, build_channel_plan, channels
from .core.tables import CorrespondenceTables
from .core.timeline import Resampler, ResampleReport, resample
from .take_io import TakeArrays, load_take

Report = Callable[[str, str], None]
Progress = Callable[[float, str], None]

IK_FK_PROPERTY = "ik_fk"
BLOCK_FRAMES = 1024
"""Frames resampled, solved and converted at a time by :func:`bake_take`."""
MIN_BLOCK_FRAMES = 160
"""No block is shorter (but a take that is): the core's quaternion functions take a
different (live, one-frame) arithmetic path for arrays of under 128 frames, which would
round differently from the whole take."""


def block_bounds(total: int, block_frames: int = BLOCK_FRAMES) -> list[tuple[int, int]]:
    """(start, stop) of each block of a ``total``-frame take: ``block_frames`` (at least
    :data:`MIN_BLOCK_FRAMES`) each, a short remainder joined to the last block."""
    size = max(int(block_frames), MIN_BLOCK_FRAMES)
    starts = list(range(0, total, size))
    if len(starts) > 1 and total - starts[-1] < MIN_BLOCK_FRAMES:
        starts.pop()
    return [(a, b) for a, b in zip(starts, [*starts[1:], total], strict=True)]


class BakeError(ValueError):
    """A bake that cannot run; the message says what is missing and what to do."""


@dataclass(frozen=True)
class BakeOptions:
    """How to bake. ``fps`` None keeps the scene's frame rate."""

    method: str = "tables"  # "tables" (correspondence tables) or "naive" (joint angles)
    target: str = "ik"  # "ik": key the IK controls; "fk": key the bones
    fps: float | None = None
    nla_strip: bool = False  # also push the action into an NLA strip named after the take
    tables: CorrespondenceTables | None = None  # None: the rig's stored tables or defaults
    profile: PerformerProfile | None = None  # None: the calibration in the take's header
    # Explicit capture times (s, the bridge's monotonic clock, as on the wire) to key, one
    # per frame, instead of the fps grid: a live recording is baked at the times it showed.
    times_s: tuple[float, ...] | None = None
    # The camera pose and the lens taken this much later than the body (s): the live
    # session's body delay minus its camera (lens) delay, so the bake aligns them alike.
    camera_offset_s: float = 0.0
    lens_offset_s: float = 0.0
    bone_map: BoneMap | None = None  # None: the rig's stored bone map, else detected

    def check(self) -> None:
        if self.method not in ("tables", "naive"):
            raise BakeError(f"method {self.method!r}: expected 'tables' or 'naive'")
        if self.target not in ("ik", "fk"):
            raise BakeError(f"target {self.target!r}: expected 'ik' or 'fk'")
        if self.fps is not None and not (1 <= self.fps <= 1000):
            raise BakeError(f"fps {self.fps}: expected a frame rate from 1 to 1000")


@dataclass
class BakeResult:
    """What a bake made and measured."""

    action: bpy.types.Action
    camera_action: bpy.types.Action | None
    frames: int
    fps: float
    resample: ResampleReport
    take: str
    timings_s: dict[str, float] = field(default_factory=dict)


def _print_report(level: str, message: str) -> None:
    print(f"{level}: {message}")


def _no_progress(fraction: float, message: str) -> None:
    del fraction, message


def performer_profile(
    take: TakeArrays, override: PerformerProfile | None = None
) -> PerformerProfile:
    """``override``, or the performer calibration in the take's header (the first found),
    or, for a take that performs the calibration sequence (``lucy calibrate``), the
    profile calibrated from the take itself."""
    if override is not None:
        return override
    performers = take.header.get("performers") or {}
    for name, calibration in performers.items():
        if calibration:
            try:
                return PerformerProfile.from_dict(calibration)
            except ValueError as error:
                raise BakeError(f"{take.path}: header performer {name!r}: {error}") from None
    try:
        return calibrate_take(take, name=Path(take.path).stem, source=str(take.path))
    except CalibrationError as error:
        why = str(error)
    raise BakeError(
        f"{take.path}: the take's header has no performer calibration ('performers') and "
        f"it is not a calibration take ({why}): give a saved performer profile (lucy bake "
        "--profile PROFILE.json; `lucy calibrate CALIBRATION.take --out PROFILE.json` or "
        "`lucy-bridge profile sim://...|bvh://... --out PROFILE.json` writes one)"
    )


def stored_tables(arm_obj: bpy.types.Object) -> CorrespondenceTables | None:
    """Tables edited on the rig (Lucy > Tables, kept on the armature; or the older
    ``Object["lucy_tables"]`` JSON), or None for the defaults."""
    return tables_from_armature(arm_obj)


def take_resampler(take: TakeArrays, fps: float, options: BakeOptions) -> Resampler:
    """The take's body sensors and strain, resampled to ``fps`` (or at ``options.times_s``)
    block by block (:class:`.core.timeline.Resampler`)."""
    return Resampler(
        take.times_s,
        take.positions,
        take.orientations,
        take.valid,
        fps,
        extra=take.strain if take.strain.shape[1] else None,
        names=BODY_POINTS,
        at_times_s=None
        if options.times_s is None
        else np.asarray(options.times_s) - take.start_ns / 1e9,
    )


def _samples(resampler: Resampler, start: int, stop: int) -> SensorSamples:
    positions, orientations, strain = resampler.block(start, stop)
    if strain is None:
        strain = np.zeros((len(positions), STRAIN_CHANNEL_COUNT))
    return SensorSamples(
        resampler.grid[start:stop],
        positions,
        orientations,
        np.ones(positions.shape[:2], bool),
        strain,
    )


class SolvedBlocks:
    """The solver's poses of a take's blocks, in order, solved one block ahead on a worker
    thread: ``with SolvedBlocks(...) as blocks: for start, stop, pose, samples in blocks``;
    the poses come without their fingers (``solver.add_fingers(pose, samples)``).

    The worker touches only the solver and the resampler (numpy, never bpy); an error there
    is raised again in the caller's thread, and leaving the ``with`` early stops the
    worker. ``busy_s`` is the worker's solving time, ``wall_s`` the whole loop's."""

    def __init__(self, solver, resampler: Resampler, bounds: list[tuple[int, int]]) -> None:
        self._solver = solver
        self._resampler = resampler
        self._bounds = bounds
        self._queue: queue.Queue = queue.Queue(maxsize=2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._work, name="lucy-bake-solver", daemon=True)
        self.busy_s = 0.0
        self.wall_s = 0.0
        self._started = 0.0

    def _work(self) -> None:
        try:
            for start, stop in self._bounds:
                if self._stop.is_set():
                    return
                began = time.perf_counter()
                samples = _samples(self._resampler, start, stop)
                # The fingers (stateless) are left to the caller's thread, which has less
                # to do: the two threads then take about as long.
                pose = self._solver.solve(samples, path="batch", fingers=False)
                self.busy_s += time.perf_counter() - began
                self._put((start, stop, pose, samples))
            self._put(None)
        except BaseException as error:  # handed to the caller's thread
            self._put(error)

    def _put(self, item) -> None:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    @property
    def running(self) -> bool:
        """Whether the worker thread is still solving (or waiting to hand a block over)."""
        return self._thread.is_alive()

    def __enter__(self) -> SolvedBlocks:
        self._started = time.perf_counter()
        self._thread.start()
        return self

    def __iter__(self):
        while True:
            item = self._queue.get()
            if item is None:
                return
            if isinstance(item, BaseException):
                raise item
            yield item

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.wall_s = time.perf_counter() - self._started


def _solver(take: TakeArrays, character, options: BakeOptions, tables):
    profile = performer_profile(take, options.profile)
    if options.method == "naive":
        return NaiveRetargeter(profile, character), profile
    return Retargeter(profile, character, tables), profile


def solve_take(
    take: TakeArrays,
    fps: float,
    character,
    options: BakeOptions,
    tables: CorrespondenceTables | None,
) -> tuple[np.ndarray, CharacterPose, ResampleReport, object, PerformerProfile]:
    """Resample the take to ``fps`` and retarget all of it in one pass (the whole-take
    reference the streaming bake is held equal to; memory grows with the take).

    Returns (grid_s, pose, resample report, solver, profile).
    """
    resampler = take_resampler(take, fps, options)
    solver, profile = _solver(take, character, options, tables)
    pose = solver.solve(_samples(resampler, 0, len(resampler)))
    return resampler.grid, pose, resampler.report, solver, profile


def _warn_about_the_rig(arm_obj: bpy.types.Object, character, report: Report) -> None:
    """Say so when the keys will not show as expected: a character of implausible size
    (an armature in centimetres), or mapped bones that constraints drive (Rigify's
    generated DEF- bones follow its controls, which override keys on them)."""
    if not 0.3 <= character.height <= 4.0:
        report(
            "WARNING",
            f"{arm_obj.name}: the character stands {character.height:.2f} m tall; if the "
            "armature is in centimetres, scale the object by 0.01 (or import at Scale 0.01)",
        )
    # Lucy's own limb constraints are switched off by the keyed ik_fk for an FK bake.
    switched = {bone for chain in LIMB_CHAINS.values() for bone in chain}
    mapped = [character.bone_names[i] for i in character.roles.values()]
    driven = [
        name
        for name in mapped
        if name not in switched
        and any(c.enabled and c.influence > 0 for c in arm_obj.pose.bones[name].constraints)
    ]
    if driven:
        report(
            "WARNING",
            f"{arm_obj.name}: constraints drive {len(driven)} mapped bone(s) "
            f"({', '.join(driven[:3])}...), so their keys may not show; bake onto a rig "
            "whose mapped bones are free (for Rigify: the metarig)",
        )


def bake_take(
    take_path: str | Path,
    arm_obj: bpy.types.Object,
    scene: bpy.types.Scene,
    options: BakeOptions = BakeOptions(),
    report: Report = _print_report,
    progress: Progress = _no_progress,
    block_frames: int = BLOCK_FRAMES,
) -> BakeResult:
    """Bake ``take_path`` onto ``arm_obj`` (see the module docstring). The take is
    resampled, solved and converted ``block_frames`` frames at a time, the solver's and
    filters' state carried from block to block: the keys are exactly those of the whole
    take solved at once, and memory is bounded by a block (plus the keys)."""
    options.check()
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    def restart() -> None:  # a wait that belongs to no stage
        nonlocal clock
        clock = time.perf_counter()

    def lap_to(name: str) -> None:  # a stage run in blocks: its time summed
        nonlocal clock
        now = time.perf_counter()
        timings[name] += now - clock
        clock = now

    rig = rig_arrays(arm_obj)
    # The solver works on the character in the performer's reference pose (arms
    # hanging); a T- or A-pose rig's changes are taken back to its own rest (the plan).
    reference = reference_pose(character_from_armature(arm_obj, options.bone_map))
    character = reference.character
    # Deform bones, and the bones playing a role (a metarig or mocap skeleton may not
    # mark them deforming).
    deform = {b.name for b in arm_obj.data.bones if b.use_deform}
    deform |= {character.bone_names[i] for i in character.roles.values()}
    try:
        plan = build_channel_plan(
            character,
            rig.names,
            rig.rest,
            rig.parents,
            deform,
            options.target,
            turns=reference.turns if reference.turned else None,
        )
    except ChannelPlanError as error:
        raise BakeError(f"rig {arm_obj.name!r}: {error}") from None
    progress(0.0, "reading the take")
    take = load_take(take_path)
    report("INFO", take.describe())
    if not take.valid.any():
        raise BakeError(
            f"{take_path}: no valid samples: every point of all {len(take.times_s)} frames is "
            "lost or absent (did the devices deliver?); nothing to bake"
        )
    lap("read")
    fps = float(options.fps or scene.render.fps / scene.render.fps_base)
    if reference.turned:
        report("INFO", f"{arm_obj.name}: arms turned from the rest pose to hang for solving")
    _warn_about_the_rig(arm_obj, character, report)
    tables = options.tables or stored_tables(arm_obj)
    resampler = take_resampler(take, fps, options)
    resample_report = resampler.report
    if resample_report.gaps:
        report("WARNING", resample_report.describe())
    solver, profile = _solver(take, character, options, tables)
    grid = resampler.grid
    total = len(grid)

    rotated = [rig.names[b] for b in plan.rotated]
    located = [rig.names[b] for b in plan.located]
    curves = aw.pose_bone_channels(located, rotation=False, location=True)
    curves += aw.pose_bone_channels(rotated, rotation=True)
    switch = 1.0 if options.target == "ik" else 0.0
    controls = [c for c in LIMB_CHAINS if c in rig.names]
    curves += [aw.Channel(f'pose.bones["{c}"]["{IK_FK_PROPERTY}"]', 0, "IK/FK") for c in controls]
    # Every curve's values for the whole take (float32, what the keys hold), filled block
    # by block: the only array that grows with the take.
    columns = np.empty((len(curves), total), dtype=np.float32)
    n_located, n_rotated = 3 * len(located), 4 * len(rotated)
    columns[n_located + n_rotated :] = switch
    continuity = QuaternionContinuity()
    lap("setup")  # the solver's plan and tables, the curves
    timings["convert"] = 0.0
    # The solver runs a block ahead on a worker thread (numpy only: no bpy there) while
    # this thread converts the block before: numpy lets go of the GIL inside its loops,
    # so the two overlap by about a quarter on two cores, with the same numbers.
    blocks = SolvedBlocks(solver, resampler, block_bounds(total, block_frames))
    with blocks:
        for start, stop, pose, samples in blocks:
            progress(0.1 + 0.6 * start / total, "retargeting")
            restart()  # the wait for the worker is not conversion
            solver.add_fingers(pose, samples)
            rotation, location = channels(plan, pose, continuity)
            del pose
            block = columns[:, start:stop]
            block[:n_located] = location.reshape(stop - start, -1).T
            block[n_located : n_located + n_rotated] = rotation.reshape(stop - start, -1).T
            lap_to("convert")
    timings["retarget"] = blocks.busy_s
    timings["retarget_and_convert"] = blocks.wall_s

    # From here on only the camera's columns of the take are read: the body's samples (a
    # hundred megabytes for an hour's take) go before the keys are made, when the process
    # peaks.
    times_s, camera, camera_valid, header = (
        take.times_s,
        take.camera,
        take.camera_valid,
        take.header,
    )
    del take, resampler
    progress(0.7, "writing keys")
    bad = int(np.count_nonzero(~np.isfinite(columns)))
    if bad:
        # The take's values are finite (the decoder refuses anything else), so this is the
        # retargeting's doing; keys that are NaN would silently wreck the action.
        raise BakeError(f"{take_path}: the retarget produced {bad} non-finite key values")
    frames = np.arange(1, total + 1, dtype=float)
    name = Path(take_path).stem
    action, slot, bag = aw.new_slotted_action(name, arm_obj)
    aw.write_curves(bag, curves, frames, columns)
    del columns
    for pb in arm_obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    aw.assign_action(arm_obj, action, slot)
    if hasattr(solver, "tables"):
        action["lucy_tables"] = json.dumps(solver.tables.to_dict(), sort_keys=True)
    action["lucy_profile"] = json.dumps(profile.to_dict(), sort_keys=True)
    action["lucy_bake"] = json.dumps(
        {
            "take": str(Path(take_path).resolve()),
            "method": options.method,
            "target": options.target,
            "fps": fps,
            "frames": len(grid),
            "bone_map": {
                role: character.bone_names[i] for role, i in sorted(character.roles.items())
            },
        },
        sort_keys=True,
    )
    action.use_frame_range = True
    action.frame_start, action.frame_end = 1, len(grid)
    lap("keys")

    camera_action = None
    if camera is not None:
        progress(0.85, "baking the camera")
        body_times = grid + float(np.min(times_s))  # the grid on the take's clock

        def camera_at(offset_s: float) -> np.ndarray:
            return resample(
                times_s,
                np.zeros((len(times_s), 1, 3)),
                np.tile(quat.IDENTITY, (len(times_s), 1, 1)),
                camera_valid[:, None],
                fps,
                extra=camera,
                at_times_s=body_times + offset_s,
            )[3]

        camera_columns = camera_at(options.camera_offset_s)
        if options.lens_offset_s != options.camera_offset_s:
            camera_columns[:, 6:8] = camera_at(options.lens_offset_s)[:, 6:8]
        lens = LensCalibration.from_header(header)
        camera_action = bake_camera(scene, frames, camera_columns, lens, f"{name} camera")
        lap("camera")

    if options.nla_strip:
        track = arm_obj.animation_data.nla_tracks.new()
        track.name = name
        strip = track.strips.new(name, 1, action)
        strip.action_slot = slot
    scene.frame_start, scene.frame_end = 1, len(grid)
    scene.render.fps, scene.render.fps_base = _fps_fraction(fps)
    progress(1.0, "done")
    report("INFO", f"baked {len(grid)} frames at {fps:g} fps into {action.name!r}")
    return BakeResult(action, camera_action, len(grid), fps, resample_report, name, timings)


def _fps_fraction(fps: float) -> tuple[int, float]:
    """Blender's (fps, fps_base) for a frame rate, exact for the NTSC rates."""
    for rate in (24, 30, 60, 120):
        if abs(fps - rate * 1000 / 1001) < 1e-3:
            return rate, 1.001
    return round(fps), round(fps) / fps
