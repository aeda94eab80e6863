"""The live path: one frame on Python floats, for the live session's tick.

Live driving solves one frame per call. The batch path (:mod:`.batch`) at N = 1 spends
nearly all its time in numpy's per-call cost (a few hundred calls on arrays of a few
elements), so one frame runs here instead: the same stages in the same order on tuples of
floats (:mod:`lucy_live.common.rotation_floats`, :mod:`..scalar`).

Measured (``bench/solver.py --paths-only``, ``docs/bench-solver.md``; the two paths
alternated frame by frame in one process over frames 50-599 of the bench's take, 10
repetitions, on the shared 2-core build machine): the batch path at N = 1 takes 5.64x
this path's time for the tables solver (5.35 ms against 0.95 ms median), 7.56x for the
naive baseline, and ``rig_channels.channels`` at N = 1 5.41x ``channels_one`` (a run
under heavier load gave 10.1x, 13.3x and 14.8x). Scaled onto the live bench's idle-machine
tick (``docs/bench-live.md``: 1.14 ms median, solve stage 0.48 ms, 2.17 ms with the
depsgraph, p99 3.58 ms), the batch path would add about 3.1 ms: a tick median near 4.2 ms
against the 0.8 ms target, 5.2 ms with the depsgraph against 1.5 ms, p99 near 6.6 ms
against 3 ms. The batch path's solve stage alone (0.48 ms x 5.64 = 2.7 ms) is over both
median targets, so the float path stays, for about 1,000 lines (this module, :mod:`..scalar` and
the one-frame twins beside their numpy functions).

It reads the plan's float copies (:class:`.plan.LivePlan`, ``plan.live``), advances the
same :class:`.state.SolverState` through the state objects' one-frame ``step`` methods
(so a stream may mix single frames and batches), and reads the tables it is given each
frame (rows captured live apply at once). It never calls the batch path.

Every function here is the float twin of the :mod:`.batch` function of the same name
(its docstring says so; the one-frame helpers of the other modules are named ``X_one`` or
``step`` beside their numpy ``X`` or ``__call__``). Arguments are the batch function's
without the frame axis: per-side values are lists (left, right), vectors and quaternions
tuples. ``tests/addon/core/test_float_twins.py`` checks each pair on random input and that
no float function lacks its twin; ``test_live_frame_equivalence.py`` solves takes both
ways and requires every pose output to agree to 1e-9 (they differ by rounding, ~1e-14).
Units: metres, seconds, radians; quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ....common import rotation_floats as rot
from ....common.body import FOOT_L, HAND_L, HEAD, NECK, WAIST, SensorSamples
from .. import scalar as s
from ..feet import flatten_on_floor_one, keep_above_floor_one
from ..tables import CorrespondenceTables
from .plan import (
    CHEST_COLUMN,
    HEAD_COLUMN,
    HIPS_COLUMN,
    NECK_COLUMN,
    SPINE_STEP_BONES,
    LimbFrameFloats,
    RestLimbFloats,
    SolverPlan,
)
from .pose import CharacterPose
from .state import SolverState

_FORWARD = (0.0, -1.0, 0.0)
_DOWN = (0.0, 0.0, -1.0)
_STEP_BONES = tuple(SPINE_STEP_BONES.tolist())


# ----------------------------------------------------------------------------------------
# The performer: segments, attention points, filtering.


def segments(plan: SolverPlan, state: SolverState, frames: SensorSamples, time_s: float):
    """Float twin of :func:`.batch.segments`: segment orientations and attention points
    (seven each, body order)."""
    live = plan.live
    positions, sensor_q = state.hold.step(frames)
    seg_q = [
        rot.quat_multiply(tuple(q), m) for q, m in zip(sensor_q, live.mount_conjugates, strict=True)
    ]
    pelvis = seg_q[WAIST]
    twist = rot.quat_positive_w(rot.quat_multiply(rot.quat_conjugate(pelvis), seg_q[NECK]))
    if state.twist_filter is not None:
        (twist,) = state.twist_filter.step([list(twist)], time_s, (4,))
        twist = rot.quat_normalise(tuple(twist))
    seg_q[NECK] = rot.quat_multiply(pelvis, twist)
    points = [
        s.sub(tuple(pos), rot.quat_rotate(q, off))
        for pos, q, off in zip(positions, seg_q, live.sensor_offsets, strict=True)
    ]
    return seg_q, points


def filtered(state: SolverState, points, body, time_s: float):
    """Float twin of :func:`.batch.filtered`: waist and ankles in the studio, ``body``
    points as the chest sees them. Unlike the batch twin it also writes the filtered
    waist and ankles into ``points`` (the batch caller does that on its copy)."""
    grounded = [points[WAIST], points[FOOT_L], points[FOOT_L + 1]]
    if state.point_filter is not None:
        both = state.point_filter.step([*grounded, *body], time_s, (3 + len(body), 3))
        grounded = [tuple(v) for v in both[:3]]
        body = [tuple(v) for v in both[3:]]
    points[WAIST], points[FOOT_L], points[FOOT_L + 1] = grounded
    return grounded, body


def performer_extremities(
    plan: SolverPlan, state: SolverState, frames: SensorSamples, time_s: float
):
    """Float twin of :func:`.batch.performer_extremities`: (segment orientations, points
    with the waist and ankles filtered, palms, body points (palm L, palm R, head as the
    chest sees them, filtered), the unfiltered ankles)."""
    seg_q, points = segments(plan, state, frames, time_s)
    chest, hand_q = seg_q[NECK], seg_q[HAND_L : HAND_L + 2]
    neck = points[NECK]
    perf_palm = plan.live.perf_palm
    palms = [s.add(points[HAND_L + i], rot.quat_rotate(hand_q[i], perf_palm[i])) for i in (0, 1)]
    body = [rot.quat_rotate_inverse(chest, s.sub(v, neck)) for v in (*palms, points[HEAD])]
    raw_ankles = [points[FOOT_L], points[FOOT_L + 1]]
    _grounded, body = filtered(state, points, body, time_s)
    return seg_q, points, palms, body, raw_ankles


# ----------------------------------------------------------------------------------------
# The correspondence tables.


def normalise(frames: tuple[LimbFrameFloats, ...], relative) -> list[float]:
    """Float twin of :meth:`..normalise.LimbFrames.normalise`: five extremities' points
    (metres, each in its reference frame) to the 15 normalised values, table order."""
    return [
        (value - root[a]) * signs[a] / length
        for rel, (root, signs, length) in zip(relative, frames, strict=True)
        for a, value in enumerate(rel)
    ]


def denormalise(frames: tuple[LimbFrameFloats, ...], values) -> list[tuple]:
    """Float twin of :meth:`..normalise.LimbFrames.denormalise`: 15 normalised values to
    five extremities' points (metres, each in its reference frame)."""
    return [
        tuple(values[3 * e + a] * signs[a] * length + root[a] for a in range(3))
        for e, (root, signs, length) in enumerate(frames)
    ]


def table_targets(plan: SolverPlan, tables: CorrespondenceTables, seg_q, points, body):
    """Float twin of :func:`.batch.table_targets`: the character's five extremity targets
    (hand L, hand R, foot L, foot R, head; metres, each in its segment's frame)."""
    pelvis, waist = seg_q[WAIST], points[WAIST]
    relative = [
        body[0],
        body[1],
        rot.quat_rotate_inverse(pelvis, s.sub(points[FOOT_L], waist)),
        rot.quat_rotate_inverse(pelvis, s.sub(points[FOOT_L + 1], waist)),
        body[2],
    ]
    values = tables.evaluate_one(normalise(plan.live.perf_norm, relative))
    return denormalise(plan.live.char_norm, values)


# ----------------------------------------------------------------------------------------
# Root and spine.


def spine(plan: SolverPlan, seg_q, waist):
    """Float twin of :func:`.batch.spine`: the five spine rotations (:data:`.plan.
    SPINE_ROLES` order), the hips head and the neck base."""
    pelvis, chest, head_q = seg_q[WAIST], seg_q[NECK], seg_q[HEAD]
    spine_q = [
        pelvis,
        rot.quat_slerp(pelvis, chest, 0.5),
        chest,
        rot.quat_slerp(chest, head_q, 0.5),
        head_q,
    ]
    steps = [
        rot.quat_rotate(spine_q[b], off)
        for b, off in zip(_STEP_BONES, plan.live.spine_steps, strict=True)
    ]
    hips = s.add(waist, steps[0])
    neck = s.add(s.add(s.add(hips, steps[1]), steps[2]), steps[3])
    return spine_q, hips, neck


def root_and_spine(plan: SolverPlan, seg_q, waist, head_target):
    """Float twin of :func:`.batch.root_and_spine`: (character waist, spine rotations,
    hips head, neck base), the neck aimed at ``head_target`` (chest frame)."""
    leg_ratio = plan.leg_ratio
    char_waist = (waist[0] * leg_ratio, waist[1] * leg_ratio, waist[2] * plan.waist_z_ratio)
    spine_q, hips, char_neck = spine(plan, seg_q, char_waist)
    head_target = rot.quat_rotate(seg_q[NECK], head_target)
    head_now = rot.quat_rotate(spine_q[NECK_COLUMN], plan.live.head_offset)
    spine_q[NECK_COLUMN] = rot.quat_multiply(
        rot.quat_from_two_vectors(head_now, head_target), spine_q[NECK_COLUMN]
    )
    return char_waist, spine_q, hips, char_neck


# ----------------------------------------------------------------------------------------
# Bend directions and limbs.


def elbow_directions(plan: SolverPlan, chest_q, shoulder_to_wrist):
    """Float twin of :func:`.batch.elbow_directions`: the two elbows' bend directions
    (studio frame) from the chest and the arm axes (left, right)."""
    live = plan.live
    out = []
    for side, axis in enumerate(shoulder_to_wrist):
        mirror = -1.0 if side else 1.0  # the right arm's rule is the left's mirrored in X
        local = rot.quat_rotate_inverse(chest_q, axis)
        local = (local[0] * mirror, local[1], local[2])
        bend = s.swing_bend_direction(local, live.elbow_axis, live.elbow_bend)
        bend = (bend[0] * mirror, bend[1], bend[2] - live.elbow_down)
        out.append(rot.quat_rotate(chest_q, bend))
    return out


def knee_directions(plan: SolverPlan, pelvis_q, hip_to_ankle, foot_q):
    """Float twin of :func:`.batch.knee_directions`: the two knees' bend directions, the
    swing rule leaned towards the toes."""
    live = plan.live
    out = []
    for axis, foot in zip(hip_to_ankle, foot_q, strict=True):
        local = rot.quat_rotate_inverse(pelvis_q, axis)
        swing = s.swing_bend_direction(local, live.knee_axis, live.knee_bend)
        toes = rot.quat_rotate_inverse(pelvis_q, rot.quat_rotate(foot, _FORWARD))
        out.append(rot.quat_rotate(pelvis_q, s.add(swing, toes)))
    return out


def limb_rotations(limbs, rest: RestLimbFloats):
    """Float twin of :func:`..ik.limb_rotations` for both sides: (upper rotations,
    lower rotations), each (left, right), of the solved ``limbs`` (per side, the tuples
    :func:`..scalar.two_bone_ik` returns)."""
    uppers, lowers = [], []
    for side, (root, middle, end, normal, _reached) in enumerate(limbs):
        upper, lower = s.limb_rotations(
            root, middle, end, normal, rest.bones[side], rest.normals[side]
        )
        uppers.append(upper)
        lowers.append(lower)
    return uppers, lowers


def performer_legs(plan: SolverPlan, seg_q, points):
    """Float twin of :func:`.batch.performer_legs`: the performer's legs (per side, the
    :func:`..scalar.two_bone_ik` tuple) and thigh orientations."""
    live = plan.live
    pelvis = seg_q[WAIST]
    hips = [s.add(points[WAIST], rot.quat_rotate(pelvis, off)) for off in live.perf_hip_offsets]
    ankles = points[FOOT_L : FOOT_L + 2]
    bend = knee_directions(
        plan,
        pelvis,
        [s.sub(a, h) for a, h in zip(ankles, hips, strict=True)],
        seg_q[FOOT_L : FOOT_L + 2],
    )
    legs, thigh_q = [], []
    for hip, ankle, direction in zip(hips, ankles, bend, strict=True):
        leg = s.two_bone_ik(hip, ankle, *live.perf_leg_lengths, direction, 0.0)
        _root, middle, _end, normal, _ = leg
        thigh_axis = s.sub(middle, hip)
        front = rot.vector_unit(rot.vector_cross(thigh_axis, normal))
        legs.append(leg)
        thigh_q.append(rot.quat_frame_rotation(_DOWN, _FORWARD, rot.vector_unit(thigh_axis), front))
    return legs, thigh_q


def performer_arms(plan: SolverPlan, seg_q, points):
    """Float twin of :func:`.batch.performer_arms`: the performer's own arms (per side,
    the :func:`..scalar.two_bone_ik` tuple)."""
    live = plan.live
    chest = seg_q[NECK]
    shoulders = [
        s.add(points[NECK], rot.quat_rotate(chest, off)) for off in live.perf_shoulder_offsets
    ]
    wrists = points[HAND_L : HAND_L + 2]
    bend = elbow_directions(
        plan, chest, [s.sub(w, sh) for w, sh in zip(wrists, shoulders, strict=True)]
    )
    return [
        s.two_bone_ik(shoulder, wrist, *live.perf_arm_lengths, direction, 0.0)
        for shoulder, wrist, direction in zip(shoulders, wrists, bend, strict=True)
    ]


# ----------------------------------------------------------------------------------------
# Feet and legs.


def planted_feet(plan: SolverPlan, state: SolverState, ankles, lift, time_s: float) -> list:
    """Float twin of :func:`.batch.planted_feet`: which performer feet are on the floor,
    low and slow (speed from the last frame)."""
    fl = plan.options.floor
    if state.last_ankles is not None:
        previous = state.last_ankles.tolist()
        previous_t = state.last_time
    else:
        previous = ankles
        previous_t = time_s - 1.0
    dt = max(time_s - previous_t, 1e-6)
    state.last_ankles = np.array(ankles)
    state.last_time = time_s
    planted = []
    for i in (0, 1):
        dx = ankles[i][0] - previous[i][0]
        dy = ankles[i][1] - previous[i][1]
        speed = math.sqrt(dx * dx + dy * dy) / dt
        planted.append(bool(lift[i] < fl.contact_height and speed < fl.contact_speed))
    return planted


def ankle_targets(
    plan: SolverPlan,
    state: SolverState,
    time_s: float,
    seg_q,
    char_waist,
    ankles,
    raw_ankles,
    mapped_feet,
):
    """Float twin of :func:`.batch.ankle_targets`: (ankle targets, floor weights, foot
    orientations, planted flags), the feet referenced to the floor, flattened, planted and
    kept above it."""
    live, opts = plan.live, plan.options
    fl = opts.floor
    ankle_height, leg_ratio = plan.ankle_height, plan.leg_ratio
    pelvis = seg_q[WAIST]
    targets = [list(s.add(char_waist, rot.quat_rotate(pelvis, mapped_feet[i]))) for i in (0, 1)]
    char_lift = [(ankles[i][2] - live.perf_ankle_height) * leg_ratio for i in (0, 1)]
    floor_weight = []
    for i in (0, 1):
        weight = 1.0 - s.smoothstep((char_lift[i] - 0.5 * fl.floor_band) / fl.floor_band)
        floor_weight.append(weight)
        floor_z = ankle_height + max(char_lift[i], 0.0)
        targets[i][2] += weight * (floor_z - targets[i][2])
    foot_q = flatten_on_floor_one(seg_q[FOOT_L : FOOT_L + 2], char_lift, fl.flat_band)
    # Contact from the unfiltered ankles: the filter's lag would plant a foot late.
    raw_lift = [raw_ankles[i][2] - live.perf_ankle_height for i in (0, 1)]
    planted = planted_feet(plan, state, raw_ankles, raw_lift, time_s)
    if opts.plant_feet:
        xy = state.planter.step([t[:2] for t in targets], planted, time_s)
        for i in (0, 1):
            targets[i][0], targets[i][1] = xy[i]
            if planted[i]:
                targets[i][2] = ankle_height
    targets = keep_above_floor_one(targets, foot_q, live.foot_points)
    return targets, floor_weight, foot_q, planted


def reach_drop(plan: SolverPlan, hip_joints, ankle_targets, on_floor) -> float:
    """Float twin of :func:`.batch.reach_drop` for one frame (metres)."""
    opts = plan.options
    if opts.reach_drop_fraction <= 0.0:
        return 0.0
    drop = 0.0
    for i in (0, 1):
        upper, lower = plan.live.leg_lengths[i]
        limit = plan.live.leg_reach_limit[i]
        dx, dy, dz = s.sub(ankle_targets[i], hip_joints[i])
        vertical = math.sqrt(max(limit * limit - dx * dx - dy * dy, 0.0))
        need = min(max(-vertical - dz, 0.0), opts.reach_drop_fraction * (upper + lower))
        drop = max(drop, on_floor[i] * need)
    return drop


def solve_legs(plan: SolverPlan, pelvis, hips, char_neck, targets, floor_weight, foot_q):
    """Float twin of :func:`.batch.solve_legs`: (legs, leg rotations, hips head, neck
    base), the hips lowered where a foot on the floor is out of reach."""
    live = plan.live
    hip_joints = [s.add(hips, rot.quat_rotate(pelvis, off)) for off in live.hip_offsets]
    drop = reach_drop(plan, hip_joints, targets, floor_weight)
    if drop > 0.0:
        hips = (hips[0], hips[1], hips[2] - drop)
        hip_joints = [(h[0], h[1], h[2] - drop) for h in hip_joints]
        char_neck = (char_neck[0], char_neck[1], char_neck[2] - drop)
    knee_dir = knee_directions(
        plan, pelvis, [s.sub(t, h) for t, h in zip(targets, hip_joints, strict=True)], foot_q
    )
    softness = plan.options.softness
    legs = []
    for i in (0, 1):
        upper, lower = live.leg_lengths[i]
        delta = s.sub(targets[i], hip_joints[i])
        distance = s.norm(delta)
        asked = s.unsoftened_distance(distance, upper + lower, softness, floor_weight[i])
        k = asked / distance if distance > 1e-9 else 1.0
        target = s.add(hip_joints[i], (delta[0] * k, delta[1] * k, delta[2] * k))
        legs.append(s.two_bone_ik(hip_joints[i], target, upper, lower, knee_dir[i], softness))
    return legs, limb_rotations(legs, live.rest_leg), hips, char_neck


# ----------------------------------------------------------------------------------------
# Hands and contacts.


def performer_landmarks(plan: SolverPlan, seg_q, points) -> list:
    """Float twin of :func:`.batch.performer_landmarks`: the performer's touchable
    landmarks (pelvis, chest, head and thighs), metres, studio frame."""
    live = plan.live
    perf_legs, perf_thigh = performer_legs(plan, seg_q, points)
    perf_origin = [points[WAIST], points[NECK], points[HEAD], perf_legs[0][0], perf_legs[1][0]]
    perf_q = [seg_q[WAIST], seg_q[NECK], seg_q[HEAD], *perf_thigh]
    return [
        s.add(perf_origin[k], rot.quat_rotate(perf_q[k], off))
        for k, off in zip(live.touch_perf_seg, live.touch_perf_off, strict=True)
    ]


def touch_slot_frames(plan: SolverPlan, spine_q, hips, char_neck, legs, leg_rot):
    """Float twin of :func:`.batch.touch_slot_frames`: (8 slot origins, 8 slot rotations)
    from the bones solved so far (metres, armature space; (w, x, y, z))."""
    live = plan.live
    chest_q, neck_q, head_q = spine_q[CHEST_COLUMN], spine_q[NECK_COLUMN], spine_q[HEAD_COLUMN]
    chest_head = s.sub(char_neck, rot.quat_rotate(chest_q, live.neck_offset))
    head_head = s.add(char_neck, rot.quat_rotate(neck_q, live.head_offset))
    shoulders = [
        s.add(chest_head, rot.quat_rotate(chest_q, off)) for off in live.char_shoulder_offsets
    ]
    slot_origin = [
        hips,
        chest_head,
        head_head,
        legs[0][0],
        legs[1][0],
        *shoulders,
        s.add(head_head, rot.quat_rotate(head_q, live.jaw_offset)),
    ]
    thigh_q = leg_rot[0]
    slot_q = [spine_q[HIPS_COLUMN], chest_q, head_q, *thigh_q, chest_q, chest_q, head_q]
    return slot_origin, slot_q


def character_landmarks(plan: SolverPlan, spine_q, hips, char_neck, legs, leg_rot) -> list:
    """Float twin of :func:`.batch.character_landmarks`: the character's touchable
    landmarks from the bones solved so far (metres, armature space)."""
    slot_origin, slot_q = touch_slot_frames(plan, spine_q, hips, char_neck, legs, leg_rot)
    return [
        s.add(slot_origin[k], rot.quat_rotate(slot_q[k], off))
        for k, off in zip(plan.live.touch_char_slot, plan.live.touch_char_off, strict=True)
    ]


def keep_out_of_body(
    plan: SolverPlan, palm_targets, hand_q, spine_q, hips, char_neck, legs, leg_rot
):
    """Float twin of :func:`.batch.keep_out_of_body`: the two palm targets moved out of
    the character's body volumes, palm or wrist, whichever needs the larger push."""
    live = plan.live
    if not live.body_volumes:
        return palm_targets
    origin, q = touch_slot_frames(plan, spine_q, hips, char_neck, legs, leg_rot)
    from_wrist = [rot.quat_rotate(hand_q[i], live.palm_offsets[i]) for i in (0, 1)]
    targets = list(palm_targets)
    for slot, start, axis, length, basis, stations, radii in live.body_volumes:
        o, r = origin[slot], q[slot]
        for i in (0, 1):
            palm = rot.quat_rotate_inverse(r, s.sub(targets[i], o))
            wrist = rot.quat_rotate_inverse(r, s.sub(s.sub(targets[i], from_wrist[i]), o))
            palm_push = s.sub(
                s.push_out_of_volume(palm, start, axis, length, basis, stations, radii), palm
            )
            wrist_push = s.sub(
                s.push_out_of_volume(wrist, start, axis, length, basis, stations, radii), wrist
            )
            push = (
                wrist_push
                if s.dot(wrist_push, wrist_push) > s.dot(palm_push, palm_push)
                else palm_push
            )
            targets[i] = s.add(targets[i], rot.quat_rotate(r, push))
    return targets


def draw_to_landmarks(
    plan: SolverPlan,
    targets,
    gaps,
    distances,
    strengths,
    hand_q,
    spine_q,
    hips,
    char_neck,
    legs,
    leg_rot,
):
    """Float twin of :func:`.batch.draw_to_landmarks`: the palm targets drawn towards the
    character's landmarks (shares by inverse square distance, so the touched landmark
    alone decides at contact). A palm out of reach of every landmark keeps its target
    exactly (target + 0 * anything finite), so without one in reach nothing is solved."""
    if not (strengths[0] > 0.0 or strengths[1] > 0.0):  # (a NaN strength is out of reach)
        return targets
    live = plan.live
    radius = plan.options.contact_radius
    scale = plan.height_ratio
    char_lm = character_landmarks(plan, spine_q, hips, char_neck, legs, leg_rot)
    out = []
    for i in (0, 1):
        target, strength = targets[i], strengths[i]
        if strength == 0.0:
            out.append(target)
            continue
        shares = [s.smoothstep(1.0 - d / radius) / (d * d + 1e-8) for d in distances[i]]
        total = max(sum(shares), 1e-12)
        palm_shift = rot.quat_rotate(hand_q[i], live.palm_offsets[i])
        goal = [0.0, 0.0, 0.0]
        for share, lm, gap, w in zip(shares, char_lm, gaps[i], live.touch_from_wrist, strict=True):
            share = share / total
            for a in range(3):
                goal[a] += share * (lm[a] + gap[a] * scale + (palm_shift[a] if w else 0.0))
        out.append(tuple(target[a] + strength * (goal[a] - target[a]) for a in range(3)))
    return out


def palm_to_palm(plan: SolverPlan, targets, palms) -> list:
    """Float twin of :func:`.batch.palm_to_palm`: palms near each other move their targets
    symmetrically about their midpoint, to the performer's gap scaled."""
    radius, scale = plan.options.contact_radius, plan.height_ratio
    gap = s.sub(palms[0], palms[1])
    weight = s.smoothstep(1.0 - s.norm(gap) / radius)
    middle = tuple(0.5 * (targets[0][a] + targets[1][a]) for a in range(3))
    wanted_l = s.add(middle, s.scale(gap, 0.5 * scale))
    wanted_r = s.sub(middle, s.scale(gap, 0.5 * scale))
    return [
        tuple(targets[0][a] + weight * (wanted_l[a] - targets[0][a]) for a in range(3)),
        tuple(targets[1][a] + weight * (wanted_r[a] - targets[1][a]) for a in range(3)),
    ]


def refine_contacts(
    plan: SolverPlan,
    targets,
    palms,
    hand_q,
    seg_q,
    points,
    spine_q,
    hips,
    char_neck,
    legs,
    leg_rot,
):
    """Float twin of :func:`.batch.refine_contacts` for one frame: the two targets."""
    live = plan.live
    if not live.touch_perf_seg:
        return targets
    perf_lm = performer_landmarks(plan, seg_q, points)
    # A joint anchor is referenced from the wrist (see the batch twin).
    wrists = points[HAND_L : HAND_L + 2]  # the palms' wrists (not filtered either)
    gaps = [
        [
            s.sub(wrist if w else palm, lm)
            for lm, w in zip(perf_lm, live.touch_from_wrist, strict=True)
        ]
        for palm, wrist in zip(palms, wrists, strict=True)
    ]
    distances = [[s.norm(g) for g in palm_gaps] for palm_gaps in gaps]
    # Strength from the nearest landmark.
    radius = plan.options.contact_radius
    full = plan.options.contact_full_within
    strengths = [s.smoothstep((1.0 - min(d) / radius) / (1.0 - full)) for d in distances]
    targets = draw_to_landmarks(
        plan,
        targets,
        gaps,
        distances,
        strengths,
        hand_q,
        spine_q,
        hips,
        char_neck,
        legs,
        leg_rot,
    )
    return palm_to_palm(plan, targets, palms)


def solve_arms(
    plan: SolverPlan, seg_q, points, palms, spine_q, hips, char_neck, legs, leg_rot, mapped_hands
):
    """Float twin of :func:`.batch.solve_arms`: (arms, arm rotations) from the table
    targets of the palms, refined against both bodies' landmarks."""
    live, opts = plan.live, plan.options
    chest, hand_q = seg_q[NECK], seg_q[HAND_L : HAND_L + 2]
    palm_targets = [s.add(char_neck, rot.quat_rotate(chest, mapped_hands[i])) for i in (0, 1)]
    if opts.refine_contacts:
        palm_targets = refine_contacts(
            plan,
            palm_targets,
            palms,
            hand_q,
            seg_q,
            points,
            spine_q,
            hips,
            char_neck,
            legs,
            leg_rot,
        )
    if opts.keep_out_of_body:
        palm_targets = keep_out_of_body(
            plan, palm_targets, hand_q, spine_q, hips, char_neck, legs, leg_rot
        )
    wrists = [
        s.sub(palm_targets[i], rot.quat_rotate(hand_q[i], live.palm_offsets[i])) for i in (0, 1)
    ]
    shoulders = [s.add(char_neck, rot.quat_rotate(chest, off)) for off in live.shoulder_offsets]
    elbow_dir = elbow_directions(
        plan, chest, [s.sub(w, sh) for w, sh in zip(wrists, shoulders, strict=True)]
    )
    arms = [
        s.two_bone_ik(shoulders[i], wrists[i], *live.arm_lengths[i], elbow_dir[i], opts.softness)
        for i in (0, 1)
    ]
    return arms, limb_rotations(arms, live.rest_arm)


# ----------------------------------------------------------------------------------------
# The pose.


def assemble(plan: SolverPlan, spine_q, arm_rot, leg_rot, hand_q, foot_q) -> list:
    """Float twin of :func:`.batch.assemble`: every bone's world delta rotation (a list
    of B quaternions): the solver's, identity elsewhere."""
    solved = [*spine_q, *arm_rot[0], *arm_rot[1], *hand_q, *leg_rot[0], *leg_rot[1], *foot_q]
    world = [rot.IDENTITY] * plan.bone_count
    for bone, source in plan.live.assembly:
        world[bone] = solved[source]
    return world


def fingers(plan: SolverPlan, frames: SensorSamples, world: list) -> None:
    """Float twin of :func:`.batch.fingers`: the finger and jaw rotations of ``world``
    (the list :func:`assemble` returns) in place, from the strain channels."""
    live = plan.live
    strain = frames.strain[0].tolist()
    channels = min(len(strain), len(live.strain_open))
    curl = s.strain_to_curl(
        strain[:channels], live.strain_open[:channels], live.strain_span[:channels]
    )
    # Channels the frame lacks bend nothing (numpy drops their rows: the same sums).
    curl += [0.0] * (len(live.strain_open) - channels)
    # A NaN curl reaches every bone through the batch path's matrix product (0 * NaN).
    poisoned = any(c != c for c in curl)
    sin, cos, multiply = math.sin, math.cos, rot.quat_multiply
    for bone, parent, axis, bends in live.finger_bones:
        angle = math.nan if poisoned else 0.0
        for channel, full in bends:
            angle += curl[channel] * full
        if angle == 0.0 or axis is None:
            # An unbent bone (or no hinge axis): the identity turn, its parent's rotation.
            world[bone] = world[parent]
            continue
        half = 0.5 * angle
        sine = sin(half)
        world[bone] = multiply(
            world[parent], (cos(half), axis[0] * sine, axis[1] * sine, axis[2] * sine)
        )


def _rotations_array(world: list) -> np.ndarray:
    """The pose's rotations (1, B, 4) from B quaternions: np.fromiter over the flattened
    floats, half the cost of np.array on 62 tuples."""
    flat = itertools.chain.from_iterable(world)
    return np.fromiter(flat, float, 4 * len(world)).reshape(1, len(world), 4)


def _pose(plan: SolverPlan, world, hips, limbs, planted) -> CharacterPose:
    """One frame's :class:`CharacterPose`: ``limbs`` arm L, arm R, leg L, leg R as
    (root, middle, end, ...) tuples."""
    return CharacterPose(
        plan.character,
        _rotations_array(world),
        np.array([hips]),
        np.array([[limb[2] for limb in limbs]]),
        np.array([[s.pole(*limb[:3]) for limb in limbs]]),
        np.array([planted]),
    )


def solve_tables(
    plan: SolverPlan, state: SolverState, tables: CorrespondenceTables, frames: SensorSamples
) -> CharacterPose:
    """Float twin of :func:`.batch.solve_tables` for one frame (``len(frames) == 1``)."""
    time_s = float(frames.times_s[0])
    seg_q, points, palms, body, raw_ankles = performer_extremities(plan, state, frames, time_s)
    mapped = table_targets(plan, tables, seg_q, points, body)
    char_waist, spine_q, hips, char_neck = root_and_spine(plan, seg_q, points[WAIST], mapped[4])
    ankles = points[FOOT_L : FOOT_L + 2]
    targets, floor_weight, foot_q, planted = ankle_targets(
        plan, state, time_s, seg_q, char_waist, ankles, raw_ankles, mapped[2:4]
    )
    legs, leg_rot, hips, char_neck = solve_legs(
        plan, seg_q[WAIST], hips, char_neck, targets, floor_weight, foot_q
    )
    arms, arm_rot = solve_arms(
        plan, seg_q, points, palms, spine_q, hips, char_neck, legs, leg_rot, mapped[0:2]
    )
    world = assemble(plan, spine_q, arm_rot, leg_rot, seg_q[HAND_L : HAND_L + 2], foot_q)
    fingers(plan, frames, world)
    return _pose(plan, world, hips, (*arms, *legs), planted)


def solve_naive(plan: SolverPlan, state: SolverState, frames: SensorSamples) -> CharacterPose:
    """Float twin of :func:`.batch.solve_naive` for one frame: the performer's own joint
    angles on the character, targets and poles by forward kinematics of the limb bones."""
    live = plan.live
    time_s = float(frames.times_s[0])
    seg_q, points = segments(plan, state, frames, time_s)
    chest = seg_q[NECK]
    wrists = [
        rot.quat_rotate_inverse(chest, s.sub(points[HAND_L + i], points[NECK])) for i in (0, 1)
    ]
    _grounded, wrists = filtered(state, points, wrists, time_s)
    for i in (0, 1):
        points[HAND_L + i] = s.add(points[NECK], rot.quat_rotate(chest, wrists[i]))
    arm_rot = limb_rotations(performer_arms(plan, seg_q, points), live.perf_rest_arm)
    leg_rot = limb_rotations(performer_legs(plan, seg_q, points)[0], live.perf_rest_leg)
    char_waist = s.scale(points[WAIST], plan.height_ratio)
    spine_q, hips, _neck = spine(plan, seg_q, char_waist)
    hand_q, foot_q = seg_q[HAND_L : HAND_L + 2], seg_q[FOOT_L : FOOT_L + 2]
    world = assemble(plan, spine_q, arm_rot, leg_rot, hand_q, foot_q)
    fingers(plan, frames, world)
    # Targets and poles where the copied angles put the limbs (forward kinematics).
    heads = {}
    for bone, parent, offset in live.limb_fk:
        if parent < 0:
            heads[bone] = s.add(hips, offset)
        else:
            heads[bone] = s.add(heads[parent], rot.quat_rotate(world[parent], offset))
    limbs = [[heads[b] for b in chain] for chain in live.limb_chains]
    pose = _pose(plan, world, hips, limbs, [False, False])
    return pose
