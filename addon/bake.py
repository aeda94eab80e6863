"""Bake a take into an ordinary, editable Blender action on the rig (and the camera).

The whole take goes through the core in one vectorised pass, then every channel is
written with ``keyframe_points.add`` + ``foreach_set`` into a slotted action (see
:mod:`.blender.action_writer`). Steps:

1. read the take (every complete frame, a crash-cut take too) and resample it by capture
   time onto the scene frame rate, bridging and reporting gaps (:mod:`.core.timeline`);
2. retarget with the correspondence tables or the naive baseline (:mod:`.core.retarget`);
3. turn the pose into armature-space matrices for every bone and invert Blender's
   parent chain into pose-bone channels (:mod:`.core.pose_space`);
4. key either the IK controls (hand and foot targets, poles, torso; what an animator
   edits) or the FK bones, plus each limb's ``ik_fk`` switch;
5. bake the studio camera from the take's FreeD data through the lens tables;
6. store the tables, performer profile and options used on the action, so a re-bake
   after a table edit is one call.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..body import BODY_POINTS, STRAIN_CHANNEL_COUNT, SensorSamples
from .blender import action_writer as aw
from .blender.camera_bake import bake_camera
from .blender.character import character_from_armature
from .blender.rig_pose import RigArrays, rig_arrays
from .core import quaternions as quat
from .core.lens import LensCalibration
from .core.pose_space import local_channels
from .core.profile import PerformerProfile
from .core.retarget import CharacterPose, NaiveRetargeter, Retargeter
from .core.tables import CorrespondenceTables
from .core.timeline import ResampleReport, resample
from .take_io import TakeArrays, load_take

Report = Callable[[str, str], None]
Progress = Callable[[float, str], None]

LIMB_CHAINS = {  # IK control -> (upper, lower, end bone), in CharacterPose.ik_poles order
    "hand_ik.L": ("upper_arm.L", "forearm.L", "hand.L"),
    "hand_ik.R": ("upper_arm.R", "forearm.R", "hand.R"),
    "foot_ik.L": ("thigh.L", "shin.L", "foot.L"),
    "foot_ik.R": ("thigh.R", "shin.R", "foot.R"),
}
POLES = {
    "hand_ik.L": "elbow_pole.L",
    "hand_ik.R": "elbow_pole.R",
    "foot_ik.L": "knee_pole.L",
    "foot_ik.R": "knee_pole.R",
}
IK_FK_PROPERTY = "ik_fk"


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
    """``override``, or the performer calibration in the take's header (the first found)."""
    if override is not None:
        return override
    performers = take.header.get("performers") or {}
    for name, calibration in performers.items():
        if calibration:
            try:
                return PerformerProfile.from_dict(calibration)
            except ValueError as error:
                raise BakeError(f"{take.path}: header performer {name!r}: {error}") from None
    raise BakeError(
        f"{take.path}: the take's header has no performer calibration ('performers'): "
        "give a saved performer profile (lucy bake --profile PROFILE.json; "
        "`lucy-bridge profile sim://...|bvh://... --out PROFILE.json` writes one)"
    )


def stored_tables(arm_obj: bpy.types.Object) -> CorrespondenceTables | None:
    """Tables kept on the rig (``Object["lucy_tables"]``, JSON), e.g. after an edit."""
    text = arm_obj.get("lucy_tables")
    if not text:
        return None
    return CorrespondenceTables.from_dict(json.loads(text))


def solve_take(
    take: TakeArrays,
    fps: float,
    character,
    options: BakeOptions,
    tables: CorrespondenceTables | None,
) -> tuple[np.ndarray, CharacterPose, ResampleReport, object, PerformerProfile]:
    """Resample the take to ``fps`` and retarget all of it in one pass.

    Returns (grid_s, pose, resample report, solver, profile).
    """
    grid, positions, orientations, strain, report = resample(
        take.times_s,
        take.positions,
        take.orientations,
        take.valid,
        fps,
        extra=take.strain if take.strain.shape[1] else None,
        names=BODY_POINTS,
    )
    if strain is None:
        strain = np.zeros((len(grid), STRAIN_CHANNEL_COUNT))
    frames = SensorSamples(
        grid, positions, orientations, np.ones(positions.shape[:2], bool), strain
    )
    profile = performer_profile(take, options.profile)
    if options.method == "naive":
        solver = NaiveRetargeter(profile, character)
    else:
        solver = Retargeter(profile, character, tables)
    return grid, solver.solve(frames), report, solver, profile


def armature_space_pose(pose: CharacterPose, rig: RigArrays) -> tuple[np.ndarray, np.ndarray]:
    """Every rig bone's armature-space change from rest (N, B, 4) (w, x, y, z) and head
    (N, B, 3) metres.

    Deform bones take the core's rotations and positions; ``torso`` moves rigidly with
    the hips; IK targets sit at the wrists and ankles with the hands' and feet's
    orientation; poles lie in each limb's bend plane; everything else stays at rest.
    """
    c = pose.character
    pose_heads = pose.bone_heads()
    n = len(pose)
    rest_heads = rig.rest[:, :3, 3]
    deltas = np.broadcast_to(quat.IDENTITY, (n, len(rig.names), 4)).copy()
    heads = np.broadcast_to(rest_heads, (n, *rest_heads.shape)).copy()
    char_index = {name: i for i, name in enumerate(c.bone_names)}
    special = {"root", "torso", *LIMB_CHAINS, *POLES.values()}
    rig_bones, char_bones = [], []
    for b, name in enumerate(rig.names):
        if name in char_index and name not in special:
            rig_bones.append(b)
            char_bones.append(char_index[name])
    deltas[:, rig_bones] = pose.rotations[:, char_bones]
    heads[:, rig_bones] = pose_heads[:, char_bones]
    if "hips" in char_index and "torso" in rig.names:
        hips = char_index["hips"]
        torso = rig.index("torso")
        delta = pose.rotations[:, hips]
        # the rigid motion taking the hips from rest to pose, applied to the torso
        deltas[:, torso] = delta
        heads[:, torso] = pose_heads[:, hips] + quat.rotate(
            delta, rest_heads[torso] - c.rest_heads[hips]
        )
    for limb, (control, (_, _, end)) in enumerate(LIMB_CHAINS.items()):
        if control not in rig.names or end not in char_index:
            continue
        e = char_index[end]
        b = rig.index(control)
        deltas[:, b] = pose.rotations[:, e]
        heads[:, b] = pose_heads[:, e]
        pole = POLES[control]
        if pole in rig.names:
            # the core's pole lies in the limb's bend plane, as the rig's poles do at rest
            heads[:, rig.index(pole)] = pose.ik_poles[:, limb]
    return deltas, heads


def _keyed_bones(rig: RigArrays, deform: set[str], target: str) -> tuple[list[str], list[str]]:
    """(bones keyed with rotation, bones keyed with location) for ``target``.

    The root, torso and hips are always keyed (at rest where the target does not move
    them), so the action plays back the same whatever the rig's pose was before.
    """
    base = [n for n in ("root", "torso", "hips") if n in rig.names]
    if target == "fk":
        rotated = base + [n for n in rig.names if n in deform and n not in base]
        return rotated, base
    # IK: the limbs' upper and lower bones are solved by Blender's IK constraints and the
    # hands and feet copy their controls' rotation, so those bones are not keyed.
    solved_by_ik = {bone for chain in LIMB_CHAINS.values() for bone in chain}
    controls = [n for n in LIMB_CHAINS if n in rig.names]
    rotated = (
        base
        + [n for n in rig.names if n in deform and n not in solved_by_ik and n not in base]
        + controls
    )
    located = base + controls + [p for p in POLES.values() if p in rig.names]
    return rotated, located


def bake_take(
    take_path: str | Path,
    arm_obj: bpy.types.Object,
    scene: bpy.types.Scene,
    options: BakeOptions = BakeOptions(),
    report: Report = _print_report,
    progress: Progress = _no_progress,
) -> BakeResult:
    """Bake ``take_path`` onto ``arm_obj`` (see the module docstring)."""
    options.check()
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    progress(0.0, "reading the take")
    take = load_take(take_path)
    report("INFO", take.describe())
    if not take.valid.any():
        raise BakeError(
            f"{take_path}: no valid samples: every point of all {len(take.times_s)} frames is "
            "lost or absent (did the devices deliver?); nothing to bake"
        )
    lap("read")
    rig = rig_arrays(arm_obj)
    if options.target == "ik":
        missing = [c for c in (*LIMB_CHAINS, *POLES.values(), "torso") if c not in rig.names]
        if missing:
            raise BakeError(
                f"rig {arm_obj.name!r} has no {', '.join(missing)}: bake with target 'fk'"
            )
    fps = float(options.fps or scene.render.fps / scene.render.fps_base)
    character = character_from_armature(arm_obj)
    tables = options.tables or stored_tables(arm_obj)
    progress(0.1, "retargeting")
    grid, pose, resample_report, solver, profile = solve_take(take, fps, character, options, tables)
    if resample_report.gaps:
        report("WARNING", resample_report.describe())
    lap("retarget")

    progress(0.5, "converting to pose channels")
    deform = {b.name for b in arm_obj.data.bones if b.use_deform}
    rotated, located = _keyed_bones(rig, deform, options.target)
    bone_deltas, bone_heads = armature_space_pose(pose, rig)
    rotation, location = local_channels(
        bone_deltas,
        bone_heads,
        quat.from_matrix(rig.rest[:, :3, :3]),
        rig.rest[:, :3, 3],
        rig.parents,
        located=[rig.index(n) for n in located],
    )
    lap("convert")

    progress(0.6, "writing keys")
    bad = int((~np.isfinite(rotation)).sum() + (~np.isfinite(location)).sum())
    if bad:
        # The take's values are finite (the decoder refuses anything else), so this is the
        # retargeting's doing; keys that are NaN would silently wreck the action.
        raise BakeError(f"{take_path}: the retarget produced {bad} non-finite key values")
    frames = np.arange(1, len(grid) + 1, dtype=float)
    name = Path(take_path).stem
    action, slot, bag = aw.new_slotted_action(name, arm_obj)
    channels = aw.pose_bone_channels(located, rotation=False, location=True)
    values = [location[:, [rig.index(n) for n in located]].reshape(len(grid), -1)]
    channels += aw.pose_bone_channels(rotated, rotation=True)
    values.append(rotation[:, [rig.index(n) for n in rotated]].reshape(len(grid), -1))
    switch = 1.0 if options.target == "ik" else 0.0
    controls = [c for c in LIMB_CHAINS if c in rig.names]
    channels += [aw.Channel(f'pose.bones["{c}"]["{IK_FK_PROPERTY}"]', 0, "IK/FK") for c in controls]
    values.append(np.full((len(grid), len(controls)), switch))
    aw.write_channels(bag, channels, frames, np.concatenate(values, axis=1))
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
        },
        sort_keys=True,
    )
    action.use_frame_range = True
    action.frame_start, action.frame_end = 1, len(grid)
    lap("keys")

    camera_action = None
    if take.camera is not None:
        progress(0.85, "baking the camera")
        _, _, _, camera_columns, _ = resample(
            take.times_s,
            np.zeros((len(take.times_s), 1, 3)),
            np.tile(quat.IDENTITY, (len(take.times_s), 1, 1)),
            take.camera_valid[:, None],
            fps,
            extra=take.camera,
        )
        lens = LensCalibration.from_header(take.header)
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
