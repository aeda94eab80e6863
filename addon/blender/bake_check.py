"""Loud rather than wrong: after a bake, do the mapped bones move with the take?

A bake writes keys; whether the rig then shows the take is Blender's to decide. A bone
whose constraints override its keys (the ``DEF-`` bones of a generated Rigify rig copy
its ``ORG-``/tweak chain; a hand-made rig's deform bones follow their own IK, Child Of
or Copy Transforms) stays where its constraints hold it, and a bake that "succeeded"
shows the rest pose throughout. :func:`check_bake` catches that:

1. the take is solved again on the rig's own preparation (the reference the bake's keys
   were made from; the solver is a small part of a bake's time), keeping only the bone
   heads of the checked roles (:data:`CHECKED_ROLES`: hands, feet, head) at
   :data:`SAMPLES` frames spread over the take;
2. at each of those frames the scene is evaluated through the depsgraph (constraints,
   drivers, IK: what the viewport and the render show) and each checked bone's
   evaluated head (armature space, taken to the character frame: metres) is compared
   with the solved one;
3. a role is off when it is farther than :attr:`BakeCheck.tolerance_m`
   (:data:`TOLERANCE` of the character's height, at least :data:`MIN_TOLERANCE_M`) at at
   least half the sampled frames (a single unreachable IK pose is not a broken rig). A
   check with an off role has failed: :meth:`BakeCheck.raise_if_failed` raises
   :class:`BakeCheckError` with the bone, the distance, the frame, what overrides the
   keys and what to do.

The cost is one retarget of the take plus :data:`SAMPLES` depsgraph evaluations: bounded,
whatever the take's length (``tests/addon/blender/test_bake_check.py`` measures it).
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from ...common import rotation_arrays as quat
from ..core.methods import DriveTarget
from ..take_io import load_take
from .bake import (  # the bake's own steps, so the check solves the take as it did
    BakeOptions,
    BakeResult,
    block_bounds,
    block_samples,
    performer_profile,
    take_resampler,
)
from .rig_preparation import plan_rig
from .tables_editor import tables_from_armature

CHECKED_ROLES = ("hand.L", "hand.R", "foot.L", "foot.R", "head")
"""The roles whose bones must follow the take: the extremities a take moves most."""
SAMPLES = 8
"""Frames evaluated, spread evenly from the take's first frame to its last."""
TOLERANCE = 0.08
"""A checked bone farther than this fraction of the character's height from where the take
puts it is off at that frame (a Rigify DEF hand left at its T-pose rest is 0.3 to 0.6 of
the height away in an ordinary take; an IK bake reaches within millimetres)."""
MISSES_SHOWN = 2
"""Roles named in full in a failure's message (the rest by role only): one line stays read."""
MIN_TOLERANCE_M = 0.03
"""The tolerance's floor in metres (a doll-sized character's IK still settles)."""

_BONE_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]')


class BakeCheckError(ValueError):
    """A bake whose mapped bones do not move with the take; the message says which bone,
    how far off, at which frame, what overrides its keys and what to do."""


@dataclass(frozen=True)
class RoleMiss:
    """A checked role whose bone does not follow the take: ``distance_m`` at ``frame``
    (its worst sampled frame), off at ``off`` of the sampled frames; ``why``: what
    overrides its keys."""

    role: str
    bone: str
    distance_m: float
    frame: int
    off: int
    why: str


@dataclass(frozen=True)
class BakeCheck:
    """The verdict on one bake. ``worst``: role -> (metres, frame) of its largest distance
    from the solved pose; ``frames``: the scene frames evaluated; ``seconds``: what the
    check cost (solve and evaluation)."""

    arm_name: str
    target: DriveTarget
    frames: tuple[int, ...]
    tolerance_m: float
    worst: dict[str, tuple[float, int]]
    misses: tuple[RoleMiss, ...]
    seconds: float
    advice: str = ""

    @property
    def passed(self) -> bool:
        return not self.misses

    def describe(self) -> str:
        """One line: how the check went."""
        if not self.worst:
            return f"bake check: {self.arm_name}: no checked role mapped; nothing compared"
        role, (distance, frame) = max(self.worst.items(), key=lambda item: item[1][0])
        verdict = "all follow the take" if self.passed else f"{len(self.misses)} do not"
        return (
            f"bake check: {self.arm_name}: {len(self.worst)} mapped bones checked at "
            f"{len(self.frames)} frames, {verdict} (farthest {role} {distance:.3f} m at frame "
            f"{frame}; tolerance {self.tolerance_m:.3f} m), {self.seconds:.2f} s"
        )

    def failure(self) -> str:
        """The error's text: every bone that does not follow, why, and what to do."""
        lines = [
            f"{m.role} ({m.bone}) stayed {m.distance_m:.2f} m from where the take puts it "
            f"at frame {m.frame} (off at {m.off} of {len(self.frames)} checked frames): {m.why}"
            for m in self.misses[:MISSES_SHOWN]
        ]
        rest = self.misses[MISSES_SHOWN:]
        if rest:
            lines.append(f"and {', '.join(m.role for m in rest)} likewise")
        return (
            f"rig {self.arm_name!r}: the bake's keys do not move its mapped bones: "
            + "; ".join(lines)
            + f". {self.advice}"
        )

    def raise_if_failed(self) -> None:
        if self.misses:
            raise BakeCheckError(self.failure())


def keyed_bones(action: bpy.types.Action) -> list[str]:
    """The pose bones ``action`` keys (in its curves' order, each once), read through the
    layered API (Blender 4.4 to 5.0)."""
    names: dict[str, None] = {}
    for layer in action.layers:
        for strip in layer.strips:
            for bag in strip.channelbags:
                for curve in bag.fcurves:
                    match = _BONE_PATH.match(curve.data_path)
                    if match:
                        names.setdefault(match.group(1).replace('\\"', '"'), None)
    return list(names)


def sample_indices(total: int, samples: int = SAMPLES) -> np.ndarray:
    """Up to ``samples`` frame indices of a ``total``-frame take, evenly from first to last."""
    if total <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.round(np.linspace(0, total - 1, min(samples, total))).astype(int))


def solved_heads(take_path, arm_obj, options: BakeOptions, result: BakeResult):
    """Step 1: (plan, roles, indices, heads (S, R, 3) m in the character frame) of the
    checked roles mapped on ``arm_obj`` at the sampled indices of the take as ``result``
    baked it (the same preparation, profile, tables and grid as the bake)."""
    rig = plan_rig(arm_obj, options.target, options.bone_map)
    take = load_take(take_path, performer=options.performer)
    resampler = take_resampler(take, result.fps, options)
    profile = performer_profile(take, options.profile)
    tables = options.tables or tables_from_armature(arm_obj)
    solver = rig.with_solver(profile, tables, options.method).solver
    del take
    roles = [r for r in CHECKED_ROLES if r in rig.character.roles]
    bones = [rig.character.roles[r] for r in roles]
    indices = sample_indices(len(resampler))
    heads = np.zeros((len(indices), len(roles), 3))
    last = int(indices[-1]) if len(indices) else -1
    for start, stop in block_bounds(len(resampler)):
        if start > last:
            break
        pose = solver.solve(block_samples(resampler, start, stop))
        inside = (indices >= start) & (indices < stop)
        if inside.any():
            heads[inside] = heads_of(pose, indices[inside] - start, bones)
    return rig, roles, indices, heads


def heads_of(pose, rows, bones) -> np.ndarray:
    """(len(rows), len(bones), 3) m: what ``pose.bone_heads()[rows][:, bones]`` is, by the
    same forward kinematics along the chains of ``bones`` only, at ``rows`` only (a
    generated Rigify rig has 700 bones: every head of every frame would cost more than
    the bake's whole solve)."""
    character = pose.character
    hips = character.roles["hips"]
    rest = character.rest_heads
    rotations = pose.rotations[rows]
    hips_position = pose.hips_position[rows]
    done: dict[int, np.ndarray] = {}

    def head(b: int) -> np.ndarray:
        if b not in done:
            parent = character.parents[b]
            if parent < 0 or b == hips:  # above the hips: at rest relative to them
                done[b] = hips_position + (rest[b] - rest[hips])
            else:
                turned = quat.rotate(rotations[:, parent], rest[b] - rest[parent])
                done[b] = head(parent) + turned
        return done[b]

    return np.stack([head(b) for b in bones], axis=1)


def evaluated_heads(arm_obj, scene, bones: list[str], frames, frame) -> np.ndarray:
    """Step 2: (S, R, 3) armature-space heads of ``bones`` as Blender evaluates them at
    each of ``frames``, taken to the character frame ``frame`` (m)."""
    out = np.zeros((len(frames), len(bones), 3))
    for k, f in enumerate(frames):
        scene.frame_set(int(f))
        evaluated = arm_obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        out[k] = [tuple(evaluated.pose.bones[b].head) for b in bones]
    return frame.points_to_character(out)


def why_not_moving(arm_obj, bone: str, keyed: set[str]) -> str:
    """What overrides ``bone``'s keys: its own or the nearest ancestor's constraints, a
    driver, or nothing keyed along its chain."""
    if arm_obj.mode == "EDIT":
        return "the armature is in Edit Mode, which shows no pose (switch to Object Mode)"
    pose_bone = arm_obj.pose.bones[bone]
    chain = [pose_bone, *pose_bone.parent_recursive]
    for at in chain:
        active = [c for c in at.constraints if c.enabled and c.influence > 0]
        if active:
            whose = "its" if at is pose_bone else f"its parent {at.name}'s"
            named = ", ".join(_constraint_text(c) for c in active[:3])
            return f"{whose} constraints {named} override the keys"
    animation = arm_obj.animation_data
    drivers = animation.drivers if animation is not None else ()
    driven = {at.name for at in chain} & {m.group(1) for m in _driver_bones(drivers)}
    if driven:
        return f"drivers move {sorted(driven)[0]} and override the keys"
    if not keyed & {at.name for at in chain}:
        return "no bone of its chain is keyed by this target"
    return "its keys do not reach it (check the rig's modifiers and parenting)"


def _driver_bones(drivers):
    for curve in drivers:
        match = _BONE_PATH.match(curve.data_path)
        if match:
            yield match


def _constraint_text(constraint) -> str:
    kind = constraint.type.replace("_", " ").title()
    subtarget = getattr(constraint, "subtarget", "") or getattr(constraint, "pole_subtarget", "")
    return f"{kind} from {subtarget}" if subtarget else kind


def _advice(asked: DriveTarget, mode: str) -> str:
    """What to do about a failed check of a bake that asked for ``asked`` onto an
    armature in ``mode``."""
    if mode == "EDIT":
        return "Switch the armature to Object or Pose Mode and bake again."
    remap = (
        "map the role to the bone that moves it (the Lucy tab's Bone Map, or lucy bake "
        "--bone-map FILE.json)"
    )
    if asked is not DriveTarget.AUTO:
        return f"Bake with --target auto so its controls are keyed, or {remap}."
    return f"To fix: {remap}, or bake onto a rig whose mapped bones are free."


def check_bake(
    take_path: str | Path,
    arm_obj: bpy.types.Object,
    scene: bpy.types.Scene,
    options: BakeOptions,
    result: BakeResult,
) -> BakeCheck:
    """Check ``result`` (a :func:`.bake.bake_take` of ``take_path`` onto ``arm_obj`` with
    ``options``) as the module docstring says. The scene's current frame is restored."""
    started = time.perf_counter()
    rig, roles, indices, solved = solved_heads(take_path, arm_obj, options, result)
    character = rig.character
    bones = [character.bone_names[character.roles[r]] for r in roles]
    frames = tuple(int(result.first_frame + i) for i in indices)
    current = scene.frame_current
    try:
        shown = evaluated_heads(arm_obj, scene, bones, frames, character.frame)
    finally:
        scene.frame_set(current)
    tolerance = max(TOLERANCE * character.height, MIN_TOLERANCE_M)
    distance = np.linalg.norm(shown - solved, axis=-1)  # (S, R) m
    keyed = set(keyed_bones(result.action)) if result.action is not None else set()
    worst, misses = {}, []
    for r, (role, bone) in enumerate(zip(roles, bones, strict=True)):
        k = int(np.argmax(distance[:, r]))
        worst[role] = (float(distance[k, r]), frames[k])
        off = int(np.count_nonzero(distance[:, r] > tolerance))
        if off and 2 * off >= len(frames):
            why = why_not_moving(arm_obj, bone, keyed)
            misses.append(RoleMiss(role, bone, float(distance[k, r]), frames[k], off, why))
    target = DriveTarget(json.loads(result.action["lucy_bake"])["target"])
    return BakeCheck(
        arm_obj.name,
        target,
        frames,
        tolerance,
        worst,
        tuple(misses),
        time.perf_counter() - started,
        _advice(DriveTarget(options.target), arm_obj.mode) if misses else "",
    )


def bake_state(scene, arm_obj) -> tuple:
    """What a bake changes that :func:`take_back` puts back."""
    anim = arm_obj.animation_data
    action = (anim.action, anim.action_slot) if anim is not None else (None, None)
    render = scene.render
    return action, (scene.frame_start, scene.frame_end, render.fps, render.fps_base)


def take_back(scene, arm_obj, result, before: tuple) -> None:
    """Take ``result``'s body action off ``arm_obj`` and out of the file (its NLA track
    too), give the rig back its own action, the scene its frame range and rate."""
    (action, slot), (start, end, fps, fps_base) = before
    anim = arm_obj.animation_data
    baked = result.action
    for track in list(anim.nla_tracks):
        if any(strip.action == baked for strip in track.strips):
            anim.nla_tracks.remove(track)
    anim.action = action
    if action is not None and slot is not None:
        anim.action_slot = slot
    bpy.data.actions.remove(baked)
    scene.frame_end = max(end, start)
    scene.frame_start, scene.frame_end = start, end
    scene.render.fps, scene.render.fps_base = fps, fps_base
