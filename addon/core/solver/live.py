"""The live path: one frame on Python floats, for the live session's tick.

Live driving solves one frame per call. The batch path (:mod:`.batch`) would then spend
nearly all its time in numpy's per-call cost (~300 calls on arrays of a few elements,
~1.9 ms), so one frame runs here instead: the same stages in the same order on tuples of
floats (:mod:`lucy_live.common.rotation_floats`, :mod:`..scalar`), about 0.25 ms. It reads the
plan's float copies (``plan.live``), advances the same :class:`.state.SolverState`
through the state objects' one-frame ``step`` methods (so a stream may mix single frames
and batches), and reads the tables it is given each frame (rows captured live apply at
once). It never calls the batch path.

Keep it in step with :mod:`.batch`: each function names the one it mirrors, and
``tests/addon/core/test_live_frame_equivalence.py`` solves takes both ways (frame by
frame and at once, with several option sets) and requires every pose output to agree to
1e-9 (they differ by rounding only, ~1e-14). Units: metres, seconds, radians;
quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ....common import rotation_floats as rot
from ....common.body import FOOT_L, HAND_L, HEAD, NECK, WAIST, SensorSamples
from .. import scalar as s
from ..tables import CorrespondenceTables
from .plan import SolverPlan
from .pose import CharacterPose
from .state import SolverState

_FORWARD = (0.0, -1.0, 0.0)
_DOWN = (0.0, 0.0, -1.0)


def _segments(plan: SolverPlan, state: SolverState, frames: SensorSamples, time_s: float):
    """batch.segments: segment orientations and attention points (7 each)."""
    live = plan.live
    positions, sensor_q = state.hold.step(frames)
    seg_q = [
        rot.quat_multiply(tuple(q), m)
        for q, m in zip(sensor_q, live["mount_conjugates"], strict=True)
    ]
    pelvis = seg_q[WAIST]
    twist = rot.quat_positive_w(rot.quat_multiply(rot.quat_conjugate(pelvis), seg_q[NECK]))
    if state.twist_filter is not None:
        (twist,) = state.twist_filter.step([list(twist)], time_s, (4,))
        twist = rot.quat_normalise(tuple(twist))
    seg_q[NECK] = rot.quat_multiply(pelvis, twist)
    points = [
        s.sub(tuple(pos), rot.quat_rotate(q, off))
        for pos, q, off in zip(positions, seg_q, live["sensor_offsets"], strict=True)
    ]
    return seg_q, points


def _filtered(state: SolverState, points, body, time_s: float):
    """batch.filtered: waist and ankles in the studio, ``body`` points as the chest sees
    them; writes the filtered waist and ankles into ``points``."""
    grounded = [points[WAIST], points[FOOT_L], points[FOOT_L + 1]]
    if state.point_filter is not None:
        both = state.point_filter.step([*grounded, *body], time_s, (3 + len(body), 3))
        grounded = [tuple(v) for v in both[:3]]
        body = [tuple(v) for v in both[3:]]
    points[WAIST], points[FOOT_L], points[FOOT_L + 1] = grounded
    return grounded, body


def _spine(plan: SolverPlan, seg_q, waist):
    """batch.spine: rotations (hips, spine, chest, neck, head), hips, neck."""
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
        for b, off in zip((0, 0, 1, 2), plan.live["spine_steps"], strict=True)
    ]
    hips = s.add(waist, steps[0])
    neck = s.add(s.add(s.add(hips, steps[1]), steps[2]), steps[3])
    return spine_q, hips, neck


def _elbow_direction(plan: SolverPlan, chest, shoulder_to_wrist, side: int):
    """batch.elbow_directions for one arm (left, or the right mirrored in X)."""
    live = plan.live
    mirror = -1.0 if side else 1.0
    local = rot.quat_rotate_inverse(chest, shoulder_to_wrist)
    local = (local[0] * mirror, local[1], local[2])
    out = s.swing_bend_direction(local, live["elbow_axis"], live["elbow_bend"])
    out = (out[0] * mirror, out[1], out[2] - live["elbow_down"])
    return rot.quat_rotate(chest, out)


def _limb_rotations(limb, rest, side: int):
    bones, normals = rest
    root, middle, end, normal, _reached = limb
    return s.limb_rotations(root, middle, end, normal, bones[side], normals[side])


def _rotations(plan: SolverPlan, frames, spine_q, arm_rot, leg_rot, hand_q, foot_q):
    """batch.assemble then batch.fingers: the pose's rotations (1, B, 4)."""
    live = plan.live
    count = plan.bone_count
    solved = [
        *spine_q,
        arm_rot[0][0],
        arm_rot[1][0],
        arm_rot[0][1],
        arm_rot[1][1],
        *hand_q,
        leg_rot[0][0],
        leg_rot[1][0],
        leg_rot[0][1],
        leg_rot[1][1],
        *foot_q,
    ]
    # Curl per channel, bend angle per bone, each bone turned from its parent (all bones as
    # floats, then one array: numpy would cost more per bone than this).
    strain = frames.strain[0].tolist()
    strain_open, strain_span = live["strain_open"], live["strain_span"]
    channels = min(len(strain), len(strain_open))
    curl = []
    for raw, open_raw, span in zip(
        strain[:channels], strain_open[:channels], strain_span[:channels], strict=True
    ):
        if span == 0.0:  # numpy's division: +-inf, or NaN for 0 / 0
            x = math.copysign(math.inf, raw - open_raw) if raw != open_raw else math.nan
        else:
            x = (raw - open_raw) / span
        curl.append(min(max(x, 0.0), 1.0))  # NaN stays NaN, as numpy's clip
    # Channels the frame lacks bend nothing (numpy drops their rows: the same sums).
    curl += [0.0] * (len(strain_open) - channels)
    # A NaN curl reaches every bone through the batch path's matrix product (0 * NaN).
    poisoned = any(c != c for c in curl)
    world = [rot.IDENTITY] * count
    for bone, source in live["assembly"]:
        world[bone] = solved[source]
    sin, cos, multiply = math.sin, math.cos, rot.quat_multiply
    for bone, parent, axis, bends in live["finger_bones"]:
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
    # np.fromiter over the flattened floats: half the cost of np.array on 62 tuples.
    flat = itertools.chain.from_iterable(world)
    return np.fromiter(flat, float, 4 * count).reshape(1, count, 4)


def solve_tables(
    plan: SolverPlan, state: SolverState, tables: CorrespondenceTables, frames: SensorSamples
) -> CharacterPose:
    """batch.solve_tables for one frame (``len(frames) == 1``)."""
    live = plan.live
    opts = plan.options
    fl = opts.floor
    time_s = float(frames.times_s[0])

    seg_q, points = _segments(plan, state, frames, time_s)
    pelvis, chest = seg_q[WAIST], seg_q[NECK]
    hand_q = seg_q[HAND_L : HAND_L + 2]
    foot_q = seg_q[FOOT_L : FOOT_L + 2]
    neck = points[NECK]
    perf_palm = live["perf_palm"]
    palms = [s.add(points[HAND_L + i], rot.quat_rotate(hand_q[i], perf_palm[i])) for i in (0, 1)]
    body = [rot.quat_rotate_inverse(chest, s.sub(v, neck)) for v in (*palms, points[HEAD])]
    raw_ankles = (points[FOOT_L], points[FOOT_L + 1])
    grounded, body = _filtered(state, points, body, time_s)
    waist, ankles = grounded[0], grounded[1:]

    # Tables.
    relative = [
        body[0],
        body[1],
        rot.quat_rotate_inverse(pelvis, s.sub(ankles[0], waist)),
        rot.quat_rotate_inverse(pelvis, s.sub(ankles[1], waist)),
        body[2],
    ]
    normalised = [
        (value - root[a]) * mirror[a] / length
        for rel, (root, mirror, length) in zip(relative, live["perf_norm"], strict=True)
        for a, value in enumerate(rel)
    ]
    values = tables.evaluate_one(normalised)
    mapped = [
        tuple(values[3 * e + a] * mirror[a] * length + root[a] for a in range(3))
        for e, (root, mirror, length) in enumerate(live["char_norm"])
    ]

    # Root and spine.
    leg_ratio = plan.leg_ratio
    char_waist = (waist[0] * leg_ratio, waist[1] * leg_ratio, waist[2] * plan.waist_z_ratio)
    spine_q, hips, char_neck = _spine(plan, seg_q, char_waist)
    head_target = rot.quat_rotate(chest, mapped[4])
    head_now = rot.quat_rotate(spine_q[3], live["head_offset"])
    spine_q[3] = rot.quat_multiply(rot.quat_from_two_vectors(head_now, head_target), spine_q[3])

    # Legs and floor.
    ankle_height = plan.ankle_height
    ankle_targets = [
        list(s.add(char_waist, rot.quat_rotate(pelvis, mapped[2 + i]))) for i in (0, 1)
    ]
    lift = [ankles[i][2] - live["perf_ankle_height"] for i in (0, 1)]
    char_lift = [x * leg_ratio for x in lift]
    floor_weights = []
    for i in (0, 1):
        floor_weight = 1.0 - s.smoothstep((char_lift[i] - 0.5 * fl.floor_band) / fl.floor_band)
        floor_weights.append(floor_weight)
        floor_z = ankle_height + max(char_lift[i], 0.0)
        ankle_targets[i][2] += floor_weight * (floor_z - ankle_targets[i][2])
    foot_q = [  # flatten_on_floor
        rot.quat_slerp(
            q, rot.quat_yaw_only(q), 1.0 - s.smoothstep(max(char_lift[i], 0.0) / fl.flat_band)
        )
        for i, q in enumerate(foot_q)
    ]
    raw_lift = [raw_ankles[i][2] - live["perf_ankle_height"] for i in (0, 1)]
    planted = _planted(plan, state, raw_ankles, raw_lift, time_s)
    if opts.plant_feet:
        xy = state.planter.step([t[:2] for t in ankle_targets], planted, time_s)
        for i in (0, 1):
            ankle_targets[i][0], ankle_targets[i][1] = xy[i]
            if planted[i]:
                ankle_targets[i][2] = ankle_height
    for i in (0, 1):  # keep_above_floor
        z = ankle_targets[i][2]
        lowest = min(z + rot.quat_rotate(foot_q[i], pt)[2] for pt in live["foot_points"][i])
        ankle_targets[i][2] = z + max(0.0, -lowest)
    ankle_targets = [tuple(t) for t in ankle_targets]
    hip_joints = [s.add(hips, rot.quat_rotate(pelvis, live["hip_offsets"][i])) for i in (0, 1)]
    drop = _reach_drop(plan, hip_joints, ankle_targets, floor_weights)
    if drop > 0.0:
        hips = (hips[0], hips[1], hips[2] - drop)
        hip_joints = [(h[0], h[1], h[2] - drop) for h in hip_joints]
        char_neck = (char_neck[0], char_neck[1], char_neck[2] - drop)
    legs = []
    for i in (0, 1):
        hip_joint = hip_joints[i]
        knee_dir = _knee_direction(plan, pelvis, s.sub(ankle_targets[i], hip_joint), foot_q[i])
        legs.append(
            s.two_bone_ik(
                hip_joint, ankle_targets[i], *live["leg_lengths"][i], knee_dir, opts.softness
            )
        )
    leg_rot = [_limb_rotations(leg, live["rest_leg"], i) for i, leg in enumerate(legs)]

    # Hands.
    palm_targets = [s.add(char_neck, rot.quat_rotate(chest, mapped[i])) for i in (0, 1)]
    if opts.refine_contacts and live["touch_perf_seg"]:
        palm_targets = _refine_contacts(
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
    arms = []
    for i in (0, 1):
        wrist = s.sub(palm_targets[i], rot.quat_rotate(hand_q[i], live["palm_offsets"][i]))
        shoulder = s.add(char_neck, rot.quat_rotate(chest, live["shoulder_offsets"][i]))
        arms.append(
            s.two_bone_ik(
                shoulder,
                wrist,
                *live["arm_lengths"][i],
                _elbow_direction(plan, chest, s.sub(wrist, shoulder), i),
                opts.softness,
            )
        )
    arm_rot = [_limb_rotations(arm, live["rest_arm"], i) for i, arm in enumerate(arms)]

    rotations = _rotations(plan, frames, spine_q, arm_rot, leg_rot, hand_q, foot_q)
    limbs = (*arms, *legs)
    return CharacterPose(
        plan.character,
        rotations,
        np.array([hips]),
        np.array([[limb[2] for limb in limbs]]),
        np.array([[s.pole(*limb[:3]) for limb in limbs]]),
        np.array([planted]),
    )


def _knee_direction(plan: SolverPlan, pelvis, hip_to_ankle, foot_q):
    """batch.knee_directions for one leg: the swing rule, leaned towards the toes."""
    live = plan.live
    local = rot.quat_rotate_inverse(pelvis, hip_to_ankle)
    swing = s.swing_bend_direction(local, live["knee_axis"], live["knee_bend"])
    toes = rot.quat_rotate_inverse(pelvis, rot.quat_rotate(foot_q, _FORWARD))
    return rot.quat_rotate(pelvis, s.add(swing, toes))


def _reach_drop(plan: SolverPlan, hip_joints, ankle_targets, on_floor) -> float:
    """batch.reach_drop for one frame (metres)."""
    opts = plan.options
    if opts.reach_drop_fraction <= 0.0:
        return 0.0
    drop = 0.0
    for i in (0, 1):
        upper, lower = plan.live["leg_lengths"][i]
        limit = plan.live["leg_reach_limit"][i]
        dx, dy, dz = s.sub(ankle_targets[i], hip_joints[i])
        vertical = math.sqrt(max(limit * limit - dx * dx - dy * dy, 0.0))
        need = min(max(-vertical - dz, 0.0), opts.reach_drop_fraction * (upper + lower))
        drop = max(drop, on_floor[i] * need)
    return drop


def _planted(plan: SolverPlan, state: SolverState, ankles, lift, time_s: float) -> list[bool]:
    """batch.planted_feet for one frame: low and slow (speed from the last frame)."""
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


def _refine_contacts(
    plan: SolverPlan, targets, palms, hand_q, seg_q, points, spine_q, hips, neck, legs, leg_rot
):
    """batch.refine_contacts for one frame."""
    live = plan.live
    radius = plan.options.contact_radius
    scale = plan.height_ratio
    # The performer's landmarks (its pelvis, chest, head and thighs).
    perf_origin = [points[WAIST], points[NECK], points[HEAD]]
    perf_q = [seg_q[WAIST], seg_q[NECK], seg_q[HEAD]]
    for i in (0, 1):
        hip = s.add(points[WAIST], rot.quat_rotate(seg_q[WAIST], live["perf_hip_offsets"][i]))
        ankle = points[FOOT_L + i]
        bend = _knee_direction(plan, seg_q[WAIST], s.sub(ankle, hip), seg_q[FOOT_L + i])
        _root, middle, _end, normal, _ = s.two_bone_ik(
            hip, ankle, live["perf_thigh"], live["perf_shank"], bend, 0.0
        )
        thigh_axis = s.sub(middle, hip)
        front = rot.vector_unit(rot.vector_cross(thigh_axis, normal))
        perf_origin.append(hip)
        perf_q.append(rot.quat_frame_rotation(_DOWN, _FORWARD, rot.vector_unit(thigh_axis), front))
    perf_lm = [
        s.add(perf_origin[k], rot.quat_rotate(perf_q[k], off))
        for k, off in zip(live["touch_perf_seg"], live["touch_perf_off"], strict=True)
    ]
    # A joint anchor is referenced from the wrist (batch.refine_contacts).
    wrists = points[HAND_L : HAND_L + 2]  # the palms' wrists (not filtered either)
    from_wrist = live["touch_from_wrist"]
    gaps = [
        [s.sub(wrist if w else palm, lm) for lm, w in zip(perf_lm, from_wrist, strict=True)]
        for palm, wrist in zip(palms, wrists, strict=True)
    ]
    distances = [[s.norm(g) for g in palm_gaps] for palm_gaps in gaps]
    # Strength from the nearest landmark. A palm out of reach of every landmark keeps its
    # target exactly (target + 0 * anything finite): skip the character's side.
    strengths = [s.smoothstep(1.0 - min(d) / radius) for d in distances]
    if strengths[0] > 0.0 or strengths[1] > 0.0:
        targets = _draw_to_landmarks(
            plan, targets, gaps, distances, strengths, hand_q, spine_q, hips, neck, legs, leg_rot
        )
    # Palm to palm: both move symmetrically about their midpoint.
    gap = s.sub(palms[0], palms[1])
    weight = s.smoothstep(1.0 - s.norm(gap) / radius)
    middle = tuple(0.5 * (targets[0][a] + targets[1][a]) for a in range(3))
    wanted_l = s.add(middle, s.scale(gap, 0.5 * scale))
    wanted_r = s.sub(middle, s.scale(gap, 0.5 * scale))
    return [
        tuple(targets[0][a] + weight * (wanted_l[a] - targets[0][a]) for a in range(3)),
        tuple(targets[1][a] + weight * (wanted_r[a] - targets[1][a]) for a in range(3)),
    ]


def _draw_to_landmarks(
    plan: SolverPlan,
    targets,
    gaps,
    distances,
    strengths,
    hand_q,
    spine_q,
    hips,
    neck,
    legs,
    leg_rot,
):
    """The palm targets drawn towards the character's landmarks (shares by inverse
    square distance, so the touched landmark alone decides at contact)."""
    live = plan.live
    radius = plan.options.contact_radius
    scale = plan.height_ratio
    # The character's landmarks, from the bones solved so far.
    chest_q, neck_q, head_q = spine_q[2], spine_q[3], spine_q[4]
    chest_head = s.sub(neck, rot.quat_rotate(chest_q, live["neck_offset"]))
    head_head = s.add(neck, rot.quat_rotate(neck_q, live["head_offset"]))
    shoulders = [
        s.add(chest_head, rot.quat_rotate(chest_q, off)) for off in live["char_shoulder_offsets"]
    ]
    slot_origin = [
        hips,
        chest_head,
        head_head,
        legs[0][0],
        legs[1][0],
        *shoulders,
        s.add(head_head, rot.quat_rotate(head_q, live["jaw_offset"])),
    ]
    slot_q = [spine_q[0], chest_q, head_q, leg_rot[0][0], leg_rot[1][0], chest_q, chest_q, head_q]
    char_lm = [
        s.add(slot_origin[k], rot.quat_rotate(slot_q[k], off))
        for k, off in zip(live["touch_char_slot"], live["touch_char_off"], strict=True)
    ]
    out = []
    for i in (0, 1):
        target, strength = targets[i], strengths[i]
        if strength == 0.0:
            out.append(target)
            continue
        shares = [s.smoothstep(1.0 - d / radius) / (d * d + 1e-8) for d in distances[i]]
        total = max(sum(shares), 1e-12)
        palm_shift = rot.quat_rotate(hand_q[i], live["palm_offsets"][i])
        goal = [0.0, 0.0, 0.0]
        for share, lm, gap, w in zip(
            shares, char_lm, gaps[i], live["touch_from_wrist"], strict=True
        ):
            share = share / total
            for a in range(3):
                goal[a] += share * (lm[a] + gap[a] * scale + (palm_shift[a] if w else 0.0))
        out.append(tuple(target[a] + strength * (goal[a] - target[a]) for a in range(3)))
    return out


def solve_naive(plan: SolverPlan, state: SolverState, frames: SensorSamples) -> CharacterPose:
    """batch.solve_naive for one frame: the performer's own joint angles on the character,
    targets and poles by forward kinematics of the limb bones only."""
    live = plan.live
    time_s = float(frames.times_s[0])
    seg_q, points = _segments(plan, state, frames, time_s)
    chest = seg_q[NECK]
    hand_q = seg_q[HAND_L : HAND_L + 2]
    foot_q = seg_q[FOOT_L : FOOT_L + 2]
    wrists = [
        rot.quat_rotate_inverse(chest, s.sub(points[HAND_L + i], points[NECK])) for i in (0, 1)
    ]
    _grounded, wrists = _filtered(state, points, wrists, time_s)
    for i in (0, 1):
        points[HAND_L + i] = s.add(points[NECK], rot.quat_rotate(chest, wrists[i]))
    arms, legs = [], []
    for i in (0, 1):  # batch.performer_arms, batch.performer_legs
        shoulder = s.add(points[NECK], rot.quat_rotate(chest, live["perf_shoulder_offsets"][i]))
        wrist = points[HAND_L + i]
        bend = _elbow_direction(plan, chest, s.sub(wrist, shoulder), i)
        arms.append(s.two_bone_ik(shoulder, wrist, *live["perf_arm_lengths"], bend, 0.0))
        hip = s.add(points[WAIST], rot.quat_rotate(seg_q[WAIST], live["perf_hip_offsets"][i]))
        ankle = points[FOOT_L + i]
        bend = _knee_direction(plan, seg_q[WAIST], s.sub(ankle, hip), seg_q[FOOT_L + i])
        legs.append(s.two_bone_ik(hip, ankle, *live["perf_leg_lengths"], bend, 0.0))
    arm_rot = [_limb_rotations(arm, live["perf_rest_arm"], i) for i, arm in enumerate(arms)]
    leg_rot = [_limb_rotations(leg, live["perf_rest_leg"], i) for i, leg in enumerate(legs)]
    char_waist = s.scale(points[WAIST], plan.height_ratio)
    spine_q, hips, _neck = _spine(plan, seg_q, char_waist)
    rotations = _rotations(plan, frames, spine_q, arm_rot, leg_rot, hand_q, foot_q)
    # Targets and poles where the copied angles put the limbs.
    parents = live["limb_fk_parents"]
    parent_q = dict(zip(parents, map(tuple, rotations[0, parents].tolist()), strict=True))
    heads = {}
    for bone, parent, offset in live["limb_fk"]:
        if parent < 0:
            heads[bone] = s.add(hips, offset)
        else:
            heads[bone] = s.add(heads[parent], rot.quat_rotate(parent_q[parent], offset))
    limbs = [[heads[b] for b in chain] for chain in live["limb_chains"]]
    return CharacterPose(
        plan.character,
        rotations,
        np.array([hips]),
        np.array([[limb[2] for limb in limbs]]),
        np.array([[s.pole(*limb) for limb in limbs]]),
        np.zeros((1, 2), bool),
    )
