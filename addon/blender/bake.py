"""Bake a take into an ordinary, editable Blender action on the rig (and the camera).

The take streams through the core in blocks of :data:`BLOCK_FRAMES` frames (steps 1-3
per block, the solver's, filters' and quaternion signs' state carried from block to
block, so the keys are exactly those of the whole take solved at once and the memory
is bounded by a block); every channel's values fill one float32 array for the take, then
each curve is written once with ``keyframe_points.add`` + ``foreach_set`` into a slotted
action (see :mod:`.action_writer`). Steps:

1. read the take (every complete frame, a crash-cut take too) and resample it by capture
   time onto the scene frame rate, bridging and reporting gaps (:mod:`..core.timeline`);
2. retarget with the correspondence tables or the naive baseline (:mod:`..core.retarget`);
3. turn the pose into pose-bone channels (:mod:`..core.rig_channels`, the same plan the
   live tick converts one frame with);
4. key either the IK controls (hand and foot targets, poles, torso; what an animator
   edits) or the FK bones, plus each limb's ``ik_fk`` switch;
5. bake the studio camera from the take's FreeD data through the lens tables;
6. store the tables, performer profile and options used on the action, so a re-bake
   after a table edit is one call.

A take of several performers (its header's ``"cast"``) bakes one performer per call
(:attr:`BakeOptions.performer`): only that performer's frames, its own profile, an action
named after the take and the performer; frames of performer ids the cast does not have
are counted and reported, never keyed.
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

from ...common import rotation_arrays as quat
from ...common.body import BODY_POINTS, STRAIN_CHANNEL_COUNT, SensorSamples
from ...common.timecode import Timecode
from ...common.wire import PERFORMER_MAX
from ..core.bone_map import BoneMap
from ..core.calibration import CalibrationError, calibrate_take
from ..core.delays import LiveDelays
from ..core.lens import LensCalibration
from ..core.methods import DriveTarget, RetargetMethod, choices
from ..core.pose_space import QuaternionContinuity
from ..core.profile import PerformerProfile
from ..core.retarget import CharacterPose
from ..core.rig_channels import LIMB_CHAINS, ChannelPlanError, channels
from ..core.tables import CorrespondenceTables
from ..core.timeline import Resampler, ResampleReport, resample
from ..take_io import CastError, CastMember, TakeArrays, load_take
from . import action_writer as aw
from .camera_bake import bake_camera
from .report import Report, print_report
from .rig_preparation import (
    PreparedRig,
    RigPlan,
    Solver,
    make_solver,
    plan_rig,
    use_quaternion_rotation,
)
from .tables_editor import tables_from_armature

Progress = Callable[[float, str], None]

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


MAXFRAME = 1_048_574
"""Blender's last frame (``MAXFRAME``: ``Scene.frame_end``'s hard maximum): keys are never
wrapped or clipped past it (see :func:`_within_frame_limit`)."""


@dataclass(frozen=True)
class BakeOptions:
    """How to bake. ``fps`` None: the take's timecode rate, or (a take without timecode)
    the scene's frame rate. ``start_frame`` None: the first key at the take's first
    timecode frame when the bake's rate is the timecode's rate (a live recording's
    ``times_s`` and a take without timecode: frame 1); else the first key at that frame."""

    method: RetargetMethod = RetargetMethod.TABLES
    target: DriveTarget = DriveTarget.AUTO
    fps: float | None = None
    nla_strip: bool = False  # also push the action into an NLA strip named after the take
    tables: CorrespondenceTables | None = None  # None: the rig's stored tables or defaults
    profile: PerformerProfile | None = None  # None: the calibration in the take's header
    # Explicit capture times (s, the bridge's monotonic clock, as on the wire) to key, one
    # per frame, instead of the fps grid: a live recording is baked at the times it showed.
    times_s: tuple[float, ...] | None = None
    # The live session's delays (frames at the scene's rate) a recording was shown with:
    # the camera pose and the lens are keyed at the capture times shown with each body
    # frame. None: every stream at the body's capture time.
    delays: LiveDelays | None = None
    # Seconds one of those delay frames lasted live (a session locked to the studio clock:
    # the studio's frame). None: the scene's frame as it is before the bake.
    delay_frame_s: float | None = None
    bone_map: BoneMap | None = None  # None: the rig's stored bone map, else detected
    start_frame: int | None = None  # the first key's frame (see above)
    # The performer (an id of the take's cast, 0..254) whose frames are baked; its profile
    # is the cast's (``profile`` None). 0: the first or only performer.
    performer: int = 0
    # Also key the studio camera from the take (a second rig's bake of one take leaves it).
    camera: bool = True

    def check(self) -> None:
        if self.method not in tuple(RetargetMethod):
            raise BakeError(f"method {self.method!r}: expected {choices(RetargetMethod)}")
        if self.target not in tuple(DriveTarget):
            raise BakeError(f"target {self.target!r}: expected {choices(DriveTarget)}")
        if self.fps is not None and not (1 <= self.fps <= 1000):
            raise BakeError(f"fps {self.fps}: expected a frame rate from 1 to 1000")
        if self.start_frame is not None and not (0 <= self.start_frame <= MAXFRAME):
            raise BakeError(
                f"start frame {self.start_frame}: expected a frame from 0 to {MAXFRAME}"
            )
        performer = self.performer
        if isinstance(performer, bool) or not isinstance(performer, int | np.integer):
            raise BakeError(f"performer {performer!r}: expected a performer id 0..{PERFORMER_MAX}")
        if not 0 <= performer <= PERFORMER_MAX:
            raise BakeError(f"performer {performer}: expected a performer id 0..{PERFORMER_MAX}")


@dataclass
class BakeResult:
    """What a bake made and measured. ``action`` None: a take with the studio camera's
    data only (:func:`bake_camera_take`)."""

    action: bpy.types.Action | None
    camera_action: bpy.types.Action | None
    frames: int
    fps: float
    resample: ResampleReport
    take: str
    timings_s: dict[str, float] = field(default_factory=dict)
    first_frame: int = 1  # the first key's frame (keys at first_frame .. + frames - 1)
    timecode: Timecode | None = None  # the take's first frame's studio timecode
    performer: int = 0  # the performer id baked (the take's cast)
    performer_name: str = ""
    unknown_frames: int = 0  # frames of performer ids the take's cast lacks (skipped)
    controls_kind: str = ""  # the rig's controls keyed: lucy, rigify, ik-constraints, deform bones
    target: str = ""  # the resolved target: "ik" or "fk"
    keyed: tuple[str, ...] = ()  # every bone keyed (controls, or deform bones)


def _no_progress(fraction: float, message: str) -> None:
    del fraction, message


def performer_profile(
    take: TakeArrays, override: PerformerProfile | None = None
) -> PerformerProfile:
    """``override``, or the performer's calibration in the take's header (its cast entry's
    profile, else the first calibration of its devices in ``"performers"``; a take without
    a cast: the first calibration in ``"performers"``), or, for a take that performs the
    calibration sequence (``lucy calibrate``), the profile calibrated from its frames."""
    if override is not None:
        return override
    member = take.member
    if member.profile is not None:
        try:
            return PerformerProfile.from_dict(member.profile)
        except ValueError as error:
            raise BakeError(f"{take.path}: {member.profile_field}: {error}") from None
    name = member.name if take.cast.declared else Path(take.path).stem
    try:
        return calibrate_take(take, name=name, source=str(take.path))
    except CalibrationError as error:
        why = str(error)
    whose = "" if not take.cast.declared else f" for performer {member.id} ({member.name!r})"
    raise BakeError(
        f"{take.path}: the take's header has no performer calibration{whose} ('cast', "
        f"'performers') and it is not a calibration take ({why}): give a saved performer "
        "profile (lucy bake --profile PROFILE.json; `lucy calibrate CALIBRATION.take --out "
        "PROFILE.json` or `lucy-bridge profile sim://...|bvh://... --out PROFILE.json` "
        "writes one)"
    )


def take_resampler(take: TakeArrays, fps: float, options: BakeOptions) -> Resampler:
    """The take's body sensors and strain, resampled to ``fps`` (or at ``options.times_s``)
    block by block (:class:`..core.timeline.Resampler`)."""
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


def block_samples(resampler: Resampler, start: int, stop: int) -> SensorSamples:
    """The take's samples at the resampler's grid frames ``start`` to ``stop`` (stop not
    included), as the solver takes them: every point valid (the resampler has filled
    the lost ones), strain zeros when the take has none."""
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
                samples = block_samples(self._resampler, start, stop)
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


def solve_take(
    take: TakeArrays,
    fps: float,
    character,
    options: BakeOptions,
    tables: CorrespondenceTables | None,
) -> tuple[np.ndarray, CharacterPose, ResampleReport, Solver, PerformerProfile]:
    """Resample the take to ``fps`` and retarget all of it in one pass (the whole-take
    reference the streaming bake is held equal to; memory grows with the take).

    Returns (grid_s, pose, resample report, solver, profile).
    """
    resampler = take_resampler(take, fps, options)
    profile = performer_profile(take, options.profile)
    solver = make_solver(options.method, profile, character, tables)
    pose = solver.solve(block_samples(resampler, 0, len(resampler)))
    return resampler.grid, pose, resampler.report, solver, profile


def _warn_about_the_rig(arm_obj: bpy.types.Object, rig: RigPlan, report: Report) -> None:
    """Say so when the keys will not show as expected: a character of implausible size
    (an armature in centimetres), mapped bones that constraints drive while the bake keys
    them (a rig whose controls Lucy does not know), or parents of keyed controls whose
    motion the preparation could not match to a keyed bone."""
    character = rig.character
    if rig.unmatched:
        report(
            "WARNING",
            f"{arm_obj.name}: the motion of {len(rig.unmatched)} control parent(s) "
            f"({', '.join(rig.unmatched[:3])}) follows no keyed control; the controls under "
            "them may not follow the take",
        )
    if not 0.3 <= character.height <= 4.0:
        report(
            "WARNING",
            f"{arm_obj.name}: the character stands {character.height:.2f} m tall; if the "
            "armature is in centimetres, scale the object by 0.01 (or import at Scale 0.01)",
        )
    if not rig.channel_plan.controls_set.keys_deform:
        return  # the rig's controls are keyed, not its constraint-driven deform bones
    # Lucy's own limb constraints (and a rig's own IK) are switched off for an FK bake.
    switched = {bone for chain in LIMB_CHAINS.values() for bone in chain}
    switched |= {s.bone for s in rig.switches if s.constraint}
    switched |= rig.channel_plan.controls_set.solved_by_ik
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
            f"({', '.join(driven[:3])}...), so their keys may not show; lucy bake and Bake "
            "Take check that they do (--target auto keys a rig's own IK controls where it "
            "has them)",
        )


class StageClock:
    """Seconds each stage of a bake took (:attr:`BakeResult.timings_s`, in stage order;
    ``bench/bake.py`` reads them): :meth:`lap` ends a stage, :meth:`lap_to` adds to one
    run in blocks, :meth:`restart` skips a wait that belongs to no stage."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._clock = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = now - self._clock
        self._clock = now

    def lap_to(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + now - self._clock
        self._clock = now

    def restart(self) -> None:
        self._clock = time.perf_counter()


@dataclass
class BodyCurves:
    """The body's curves and every curve's values for the whole take (float32, what the
    keys hold; the only array that grows with the take): the located bones' locations
    (3 rows each), then the rotated bones' quaternions (4 rows each, w, x, y, z), then
    each limb's IK/FK switch (1 row each, the target's value throughout)."""

    curves: list[aw.Channel]
    columns: np.ndarray
    n_located: int
    n_rotated: int


def _read_rig(arm_obj: bpy.types.Object, options: BakeOptions) -> RigPlan:
    """Stage "read" (first half): the rig, before the take (a rig that the target cannot be
    keyed on is refused before a long take is read)."""
    try:
        return plan_rig(arm_obj, options.target, options.bone_map)
    except ChannelPlanError as error:
        raise BakeError(f"rig {arm_obj.name!r}: {error}") from None


def _read_take(take_path: str | Path, report: Report, performer: int = 0) -> TakeArrays:
    """Stage "read" (second half): every complete frame of ``performer`` in the take,
    refused when no point of any frame is valid or the take's cast has no such performer;
    frames of performer ids the cast lacks are skipped with a warning."""
    try:
        take = load_take(take_path, performer=performer)
    except CastError as error:
        raise BakeError(str(error)) from None
    if take.unknown_performers:  # said once, as a warning with the ids the cast has
        report("WARNING", f"{take.describe()}; the take's cast has {take.cast.describe()}")
    else:
        report("INFO", take.describe())
    camera_data = take.camera_valid is not None and take.camera_valid.any()
    if not take.valid.any() and not camera_data:
        raise BakeError(
            f"{take_path}: no valid samples: every point of all {len(take.times_s)} frames is "
            "lost or absent, and the take has no camera data (did the devices deliver?); "
            "nothing to bake"
        )
    return take


def _body_curves(rig: RigPlan, total: int) -> BodyCurves:
    """The curves the channel plan keys, their value rows allocated for ``total`` frames
    and the IK/FK switches' rows filled."""
    names = rig.arrays.names
    rotated = [names[b] for b in rig.channel_plan.rotated]
    located = [names[b] for b in rig.channel_plan.located]
    curves = aw.pose_bone_channels(located, rotation=False, location=True)
    curves += aw.pose_bone_channels(rotated, rotation=True)
    curves += [aw.Channel(s.data_path, 0, "IK/FK") for s in rig.switches]
    columns = np.empty((len(curves), total), dtype=np.float32)
    n_located, n_rotated = 3 * len(located), 4 * len(rotated)
    for k, switch in enumerate(rig.switches):
        columns[n_located + n_rotated + k] = switch.value(rig.target)
    return BodyCurves(curves, columns, n_located, n_rotated)


def _solve_and_convert(
    prepared: PreparedRig,
    resampler: Resampler,
    body: BodyCurves,
    block_frames: int,
    clock: StageClock,
    progress: Progress,
) -> None:
    """Stages "retarget" and "convert": every block solved and its channels written into
    ``body.columns``. The solver runs a block ahead on a worker thread (numpy only: no bpy
    there) while this thread converts the block before: numpy lets go of the GIL inside
    its loops, so the two overlap by about a quarter on two cores, with the same numbers.
    """
    solver, plan = prepared.solver, prepared.channel_plan
    n_located, n_rotated = body.n_located, body.n_rotated
    total = body.columns.shape[1]
    continuity = QuaternionContinuity()
    clock.timings["convert"] = 0.0
    blocks = SolvedBlocks(solver, resampler, block_bounds(total, block_frames))
    with blocks:
        for start, stop, pose, samples in blocks:
            progress(0.1 + 0.6 * start / total, "retargeting")
            clock.restart()  # the wait for the worker is not conversion
            solver.add_fingers(pose, samples)
            rotation, location = channels(plan, pose, continuity)
            del pose
            block = body.columns[:, start:stop]
            block[:n_located] = location.reshape(stop - start, -1).T
            block[n_located : n_located + n_rotated] = rotation.reshape(stop - start, -1).T
            clock.lap_to("convert")
    clock.timings["retarget"] = blocks.busy_s
    clock.timings["retarget_and_convert"] = blocks.wall_s


def _write_body_action(
    take_path: str | Path,
    arm_obj: bpy.types.Object,
    prepared: PreparedRig,
    profile: PerformerProfile,
    body: BodyCurves,
    frames: np.ndarray,
    fps: float,
    timecode: Timecode | None,
    member: CastMember,
    name: str,
) -> tuple[bpy.types.Action, bpy.types.ActionSlot]:
    """Stage "keys": the action of the body's curves at ``frames``, assigned to the rig,
    with the tables, profile, performer and options used stored on it (a re-bake is one
    call). It is named ``name`` (:func:`action_name`)."""
    bad = int(np.count_nonzero(~np.isfinite(body.columns)))
    if bad:
        # The take's values are finite (the decoder refuses anything else), so this is the
        # retargeting's doing; keys that are NaN would silently wreck the action.
        raise BakeError(f"{take_path}: the retarget produced {bad} non-finite key values")
    action, slot, bag = aw.new_slotted_action(name, arm_obj)
    aw.write_curves(bag, body.curves, frames, body.columns)
    use_quaternion_rotation(arm_obj)
    aw.assign_action(arm_obj, action, slot)
    solver, character = prepared.solver, prepared.character
    if hasattr(solver, "tables"):
        action["lucy_tables"] = json.dumps(solver.tables.to_dict(), sort_keys=True)
    action["lucy_profile"] = json.dumps(profile.to_dict(), sort_keys=True)
    action["lucy_bake"] = json.dumps(
        {
            "take": str(Path(take_path).resolve()),
            "method": prepared.method,
            "target": prepared.target,
            "controls": prepared.rig.controls_kind,
            "fps": fps,
            "frames": len(frames),
            "start_frame": int(frames[0]),
            "timecode_start": None if timecode is None else str(timecode),
            "timecode_rate": None if timecode is None else str(timecode.rate),
            "performer": member.id,
            "performer_name": member.name,
            "bone_map": {
                role: character.bone_names[i] for role, i in sorted(character.roles.items())
            },
        },
        sort_keys=True,
    )
    action.use_frame_range = True
    action.frame_start, action.frame_end = int(frames[0]), int(frames[-1])
    return action, slot


def action_name(take_path: str | Path, take: TakeArrays) -> str:
    """The body action's (and NLA strip's) name: the take's file stem, then the
    performer's name when the take's cast has more than one performer (two rigs baked from
    one take never share a name)."""
    stem = Path(take_path).stem
    return f"{stem} {take.member.name}" if len(take.cast.members) > 1 else stem


@dataclass(frozen=True)
class TakeCamera:
    """The take's studio camera columns (FreeD: pan, tilt, roll, x, y, z, zoom, focus),
    kept when the body's samples are let go: ``times_s`` (N,) the take's capture times,
    ``columns`` (N, 8), ``valid`` (N,), and the take's header (its lens calibration)."""

    times_s: np.ndarray
    columns: np.ndarray
    valid: np.ndarray
    header: dict


def _bake_take_camera(
    scene: bpy.types.Scene,
    camera: TakeCamera,
    grid_s: np.ndarray,
    frames: np.ndarray,
    fps: float,
    camera_after_body_s: tuple[float, float],
    action_name: str,
) -> bpy.types.Action | None:
    """Stage "camera": the studio camera keyed at ``frames``, its pose and its lens each
    sampled ``camera_after_body_s`` (pose, lens) seconds after the body's grid times
    ``grid_s`` (seconds from the take's first frame), from the frames with camera data
    only: the frames outside its first and last are not keyed. None (nothing keyed, the
    scene's camera left as it is) when fewer than two frames have camera data or none
    falls within the grid."""
    body_times = grid_s + float(np.min(camera.times_s))  # the grid on the take's clock
    # Only the frames with camera data (a FreeD camera that has not spoken yet, or one
    # lost, comes as zeros): keys only between its first and last, never from no data.
    times_s, columns = camera.times_s[camera.valid], camera.columns[camera.valid]
    if len(times_s) < 2:
        return None
    pose_after_s, lens_after_s = camera_after_body_s
    at = body_times + pose_after_s
    keyed = (at >= times_s[0]) & (at <= times_s[-1])
    if not keyed.any():
        return None

    def camera_at(offset_s: float) -> np.ndarray:
        return resample(
            times_s,
            np.zeros((len(times_s), 1, 3)),
            np.tile(quat.IDENTITY, (len(times_s), 1, 1)),
            np.ones((len(times_s), 1), bool),
            fps,
            extra=columns,
            at_times_s=body_times[keyed] + offset_s,
        )[3]

    camera_columns = camera_at(pose_after_s)
    if lens_after_s != pose_after_s:
        camera_columns[:, 6:8] = camera_at(lens_after_s)[:, 6:8]
    lens = LensCalibration.from_header(camera.header)
    return bake_camera(scene, frames[keyed], camera_columns, lens, action_name)


def _finish_scene(
    scene: bpy.types.Scene,
    arm_obj: bpy.types.Object,
    action: bpy.types.Action,
    slot: bpy.types.ActionSlot,
    options: BakeOptions,
    frames: np.ndarray,
    fps: float,
    name: str,
) -> None:
    """The scene plays the take: its frame range (the keyed ``frames``) and rate; the
    action also pushed into an NLA strip ``name`` (the action's), starting at the first
    key, when ``options.nla_strip``."""
    if options.nla_strip:
        track = arm_obj.animation_data.nla_tracks.new()
        track.name = name
        strip = track.strips.new(name, int(frames[0]), action)
        strip.action_slot = slot
    # frame_end first: a frame_start past the old frame_end would push it along.
    scene.frame_end = int(frames[-1])
    scene.frame_start, scene.frame_end = int(frames[0]), int(frames[-1])
    scene.render.fps, scene.render.fps_base = _fps_fraction(fps)


def bake_rate(take: TakeArrays, scene: bpy.types.Scene, options: BakeOptions) -> float:
    """The bake's frame rate (frames per second): ``options.fps``, else the take's
    timecode rate (a bake on the fps grid of a take with timecode), else the scene's."""
    if options.fps:
        return float(options.fps)
    timecode = take.timecode(0)
    if timecode is not None and options.times_s is None:
        return float(timecode.rate.fps)
    return float(scene.render.fps / scene.render.fps_base)


def first_key_frame(take: TakeArrays, fps: float, options: BakeOptions) -> int:
    """The frame of the first key: ``options.start_frame``; else, when the bake's grid runs
    at the take's timecode rate (``fps`` within 1e-3 of it, as Blender's 30 / 1.001 is of
    29.97), the take's first timecode frame (frames since midnight, ``Timecode.frame``);
    else 1 (a take without timecode, another rate, or a live recording's ``times_s``).

    Why key k at ``first + k`` is the timecode frame of grid instant k: the grid starts at
    the first frame's capture time t0 and steps 1 / fps; the first frame's timecode frame is
    F0 = floor(s0 * rate), s0 its studio instant (s since midnight). The capture clock and
    the studio clock differ by an offset (the bridge stamps both at the same capture), so
    grid instant k lies at studio s0 + k / fps, whose frame is floor(s0 * rate + k) = F0 + k
    when fps == rate: the same count, to within that capture-time-to-studio mapping (a
    clock that drifts against the studio's over the take would move it)."""
    if options.start_frame is not None:
        return int(options.start_frame)
    timecode = take.timecode(0)
    if timecode is None or options.times_s is not None:
        return 1
    if abs(fps - float(timecode.rate.fps)) < 1e-3:
        return timecode.frame
    return 1


def _within_frame_limit(
    take_path, take: TakeArrays, first: int, total: int, options: BakeOptions, report: Report
) -> int:
    """The first key's frame, kept inside Blender's :data:`MAXFRAME` (Blender would clip
    keys to it). A timecode start whose keys would pass it (a time of day after about 9:42
    at 30 fps, 11:39 at 25) keys from frame 1 instead, with a warning that names the
    timecode (the action's ``lucy_bake`` keeps it for conforming); a ``start_frame`` the
    user gave that cannot hold the take is refused."""
    last = first + total - 1
    if last <= MAXFRAME:
        return first
    timecode = take.timecode(0)
    start = "" if timecode is None else f" starts at timecode {timecode} ({timecode.rate}) and"
    needs = f"{take_path}:{start} needs frames {first} to {last}, past Blender's last frame "
    if options.start_frame is not None:
        raise BakeError(
            f"{needs}{MAXFRAME}: give a --start-frame N (BakeOptions.start_frame) of at most "
            f"{MAXFRAME - total + 1}"
        )
    report(
        "WARNING",
        f"{needs}{MAXFRAME}: keyed from frame 1 instead (the action records its start "
        "timecode; --start-frame N keys it elsewhere)",
    )
    return 1


def bake_take(
    take_path: str | Path,
    arm_obj: bpy.types.Object,
    scene: bpy.types.Scene,
    options: BakeOptions = BakeOptions(),
    report: Report = print_report,
    progress: Progress = _no_progress,
    block_frames: int = BLOCK_FRAMES,
) -> BakeResult:
    """Bake ``take_path`` onto ``arm_obj`` (see the module docstring). The take is
    resampled, solved and converted ``block_frames`` frames at a time, the solver's and
    filters' state carried from block to block: the keys are exactly those of the whole
    take solved at once, and memory is bounded by a block (plus the keys). The seconds
    each stage took are in :attr:`BakeResult.timings_s`: read, setup, convert, retarget,
    retarget_and_convert, keys and (with a camera) camera."""
    options.check()
    clock = StageClock()
    # The delays are frames of the rate they were live at: the studio's (a session locked
    # to the studio clock says so), else the scene's as it was, before the bake sets it.
    scene_frame_s = options.delay_frame_s or scene.render.fps_base / scene.render.fps
    rig = _read_rig(arm_obj, options)
    progress(0.0, "reading the take")
    take = _read_take(take_path, report, options.performer)
    clock.lap("read")
    if not take.valid.any():  # no body data, the studio camera's only: bake the camera
        return bake_camera_take(take_path, take, scene, options, report, scene_frame_s)

    fps = bake_rate(take, scene, options)
    if rig.reference.turned:
        report("INFO", f"{arm_obj.name}: arms turned from the rest pose to hang for solving")
    _warn_about_the_rig(arm_obj, rig, report)
    report(
        "INFO",
        f"{arm_obj.name}: keying its {rig.controls_kind} controls for target "
        f"{rig.target.value} ({len(rig.keyed_controls)} bones)",
    )
    tables = options.tables or tables_from_armature(arm_obj)
    resampler = take_resampler(take, fps, options)
    if resampler.report.gaps:
        report("WARNING", resampler.report.describe())
    profile = performer_profile(take, options.profile)
    prepared = rig.with_solver(profile, tables, options.method)
    grid = resampler.grid
    first = first_key_frame(take, fps, options)
    first = _within_frame_limit(take_path, take, first, len(grid), options, report)
    timecode = take.timecode(0)
    member, name = take.member, action_name(take_path, take)
    unknown_frames = sum(take.unknown_performers.values())
    body = _body_curves(rig, len(grid))
    clock.lap("setup")  # the solver's plan and tables, the curves

    _solve_and_convert(prepared, resampler, body, block_frames, clock, progress)
    resample_report = resampler.report
    # From here on only the camera's columns of the take are read: the body's samples (a
    # hundred megabytes for an hour's take) go before the keys are made, when the process
    # peaks.
    camera = None
    if take.camera is not None and options.camera:
        camera = TakeCamera(take.times_s, take.camera, take.camera_valid, take.header)
    several = len(take.cast.members) > 1  # the report names the performer only then
    del take, resampler
    progress(0.7, "writing keys")
    frames = np.arange(first, first + len(grid), dtype=float)
    action, slot = _write_body_action(
        take_path, arm_obj, prepared, profile, body, frames, fps, timecode, member, name
    )
    del body
    clock.lap("keys")

    camera_action = None
    if camera is not None:
        progress(0.85, "baking the camera")
        delays = options.delays or LiveDelays()
        camera_after_body_s = delays.after_body_s(scene_frame_s)
        camera_name = f"{Path(take_path).stem} camera"
        camera_action = _bake_take_camera(
            scene, camera, grid, frames, fps, camera_after_body_s, camera_name
        )
        if camera_action is None:
            report("WARNING", _NO_CAMERA_DATA.format(take=Path(take_path).name))
        clock.lap("camera")

    _finish_scene(scene, arm_obj, action, slot, options, frames, fps, name)
    progress(1.0, "done")
    at = f" from frame {first}" + ("" if timecode is None else f" (timecode {timecode})")
    # Named only in a cast of several (as the action is): a one-performer bake's line is
    # what it always was.
    who = f" of performer {member.id} ({member.name!r})" if several else ""
    report("INFO", f"baked {len(grid)} frames{who} at {fps:g} fps{at} into {action.name!r}")
    return BakeResult(
        action,
        camera_action,
        len(grid),
        fps,
        resample_report,
        Path(take_path).stem,
        clock.timings,
        first,
        timecode,
        member.id,
        member.name,
        unknown_frames,
        rig.controls_kind,
        rig.target.value,
        rig.keyed_controls,
    )


_NO_CAMERA_DATA = (
    "{take}: the studio camera never had data at the keyed frames (fewer than two camera "
    "frames with status ok or warning): not keyed; the scene keeps its camera"
)


def bake_camera_take(
    take_path: str | Path,
    take: TakeArrays,
    scene: bpy.types.Scene,
    options: BakeOptions,
    report: Report = print_report,
    delay_frame_s: float | None = None,
) -> BakeResult:
    """A take holding only the studio camera's data (no body point ever valid): the
    camera action alone, on the frames the body's would have (the take's timecode
    frames, or from ``options.start_frame``), and the scene's range and rate set to
    them; :attr:`BakeResult.action` is None (no rig is keyed, no profile needed)."""
    clock = StageClock()
    fps = bake_rate(take, scene, options)
    grid = take_resampler(take, fps, options).grid
    first = first_key_frame(take, fps, options)
    first = _within_frame_limit(take_path, take, first, len(grid), options, report)
    frames = np.arange(first, first + len(grid), dtype=float)
    delays = options.delays or LiveDelays()
    frame_s = delay_frame_s or scene.render.fps_base / scene.render.fps
    camera = TakeCamera(take.times_s, take.camera, take.camera_valid, take.header)
    camera_action = _bake_take_camera(
        scene,
        camera,
        grid,
        frames,
        fps,
        delays.after_body_s(frame_s),
        f"{Path(take_path).stem} camera",
    )
    if camera_action is None:
        raise BakeError(_NO_CAMERA_DATA.format(take=take_path) + ": nothing to bake")
    clock.lap("camera")
    keyed_start, keyed_end = (int(v) for v in camera_action.frame_range)
    scene.frame_end = keyed_end
    scene.frame_start, scene.frame_end = keyed_start, keyed_end
    scene.render.fps, scene.render.fps_base = _fps_fraction(fps)
    timecode = take.timecode(0)
    at = f" from frame {first}" + ("" if timecode is None else f" (timecode {timecode})")
    report(
        "INFO",
        f"baked the studio camera only (the take has no body data): {len(grid)} frames at "
        f"{fps:g} fps{at} into {camera_action.name!r}",
    )
    return BakeResult(
        None,
        camera_action,
        len(grid),
        fps,
        ResampleReport(source_frames=len(take.times_s), output_frames=len(grid)),
        Path(take_path).stem,
        clock.timings,
        first,
        timecode,
        take.member.id,
        take.member.name,
        sum(take.unknown_performers.values()),
    )


def _fps_fraction(fps: float) -> tuple[int, float]:
    """Blender's (fps, fps_base) for a frame rate, exact for the NTSC rates."""
    for rate in (24, 30, 60, 120):
        if abs(fps - rate * 1000 / 1001) < 1e-3:
            return rate, 1.001
    return round(fps), round(fps) / fps
