"""The batch path: the solver vectorised over N frames on numpy arrays (the reference).

:func:`solve_tables` is the paper's method and what we add (see
:mod:`lucy_live.addon.core.retarget` for the stages); :func:`solve_naive` is the baseline.
Both read only the plan (:mod:`.plan`), advance the state (:mod:`.state`) and, for the
tables method, read the tables given. The live path (:mod:`.live`) computes the same
thing for one frame on floats; ``tests/addon/core/test_live_frame_equivalence.py`` holds
the two equal. Units: metres, seconds, radians; quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

import numpy as np

from ....common import rotation_arrays as quat
from ....common.body import FOOT_L, HAND_L, HEAD, NECK, WAIST, SensorSamples
from ..feet import flatten_on_floor, keep_above_floor, smoothstep
from ..fingers import strain_to_curl
from ..ik import (
    TwoBoneSolution,
    limb_rotations,
    swing_bend_direction,
    two_bone_ik,
    unsoftened_distance,
)
from ..sensors import HoldLastValid
from ..tables import CorrespondenceTables
from .options import (
    DOWN,
    ELBOW_DOWN_BIAS,
    ELBOW_REFERENCE_AXIS,
    ELBOW_WHEN_HANGING,
    FORWARD,
    KNEE_REFERENCE_AXIS,
    KNEE_WHEN_HANGING,
    UP,
)
from .plan import (
    CHEST_COLUMN,
    ELBOW_BEND,
    HEAD_COLUMN,
    HIPS_COLUMN,
    KNEE_BEND,
    LEFT_RIGHT_MIRROR,
    NECK_COLUMN,
    SPINE_STEP_BONES,
    SolverPlan,
)
from .pose import CharacterPose
from .state import SolverState

GROUNDED = (WAIST, FOOT_L, FOOT_L + 1)
"""The points where the body meets the studio (filtered in the studio frame)."""


def segments(plan: SolverPlan, state: SolverState, frames: SensorSamples):
    """Segment orientations (N, 7, 4) and attention points (N, 7, 3).

    The chest is the pelvis times the filtered pelvis-to-chest twist. Points are not
    filtered here (see :func:`filtered`)."""
    p = plan.profile
    positions, sensor_q = state.hold(frames)
    seg_q = p.segment_orientations(sensor_q)
    pelvis = seg_q[:, WAIST]
    twist = quat.multiply(quat.conjugate(pelvis), seg_q[:, NECK])
    twist = quat.positive_w(twist)  # the twist stays far from a half turn
    if state.twist_filter is not None:
        twist = quat.normalise(state.twist_filter(twist, frames.times_s))
    seg_q = seg_q.copy()
    seg_q[:, NECK] = quat.multiply(pelvis, twist)
    return seg_q, p.attention_points(positions, seg_q)


def filtered(state: SolverState, points: np.ndarray, body: np.ndarray, times: np.ndarray):
    """One Euro filtered (waist and ankles (N, 3, 3) in the studio, ``body`` (N, K, 3)).

    The points where the body meets the studio are filtered in the studio; hands and
    head are filtered as the body sees them (relative to the neck base in the chest
    frame, ``body``): a performer turning on the spot holds those still, so the filter
    adds no lag to a turn and cannot move the hands about the chest."""
    grounded = points[:, GROUNDED]
    if state.point_filter is None:
        return grounded, body
    both = state.point_filter(np.concatenate((grounded, body), axis=1), times)
    return both[:, :3], both[:, 3:]


def spine(plan: SolverPlan, seg_q: np.ndarray, waist: np.ndarray):
    """Character spine rotations and joint positions from pelvis/chest/head.

    Returns the rotations (N, 5, 4) in :data:`.plan.SPINE_ROLES` order (columns
    :data:`.plan.HIPS_COLUMN` ...), the hips head and the neck base (N, 3) metres. Spine
    and neck are halfway (slerp) between their ends."""
    n = len(seg_q)
    spine_q = np.empty((n, 5, 4))
    spine_q[:, 0::2] = seg_q[:, WAIST : HEAD + 1]  # pelvis, chest, head (sensor order)
    spine_q[:, 1::2] = quat.slerp(seg_q[:, WAIST:HEAD], seg_q[:, NECK : HEAD + 1], 0.5)
    # waist -> hips head (by the pelvis), -> spine (hips), -> chest (spine), -> neck.
    steps = quat.rotate(spine_q[:, SPINE_STEP_BONES], plan.spine_steps)
    hips = waist + steps[:, 0]
    neck = hips + steps[:, 1] + steps[:, 2] + steps[:, 3]
    return spine_q, hips, neck


def root_and_spine(plan: SolverPlan, seg_q: np.ndarray, waist: np.ndarray, head_target):
    """The character's waist (N, 3) (the performer's moved by the leg-length ratio, its
    height by the waist-height ratio), spine rotations (N, 5, 4), hips head and neck base
    (N, 3); the neck aimed at ``head_target`` (N, 3), the head's table target in the
    chest frame. Metres, studio frame."""
    char_waist = np.empty_like(waist)
    char_waist[:, :2] = waist[:, :2] * plan.leg_ratio
    char_waist[:, 2] = waist[:, 2] * plan.waist_z_ratio
    spine_q, hips, char_neck = spine(plan, seg_q, char_waist)
    head_target = quat.rotate(seg_q[:, NECK], head_target)
    head_now = quat.rotate(spine_q[:, NECK_COLUMN], plan.spine_offsets.head)
    spine_q[:, NECK_COLUMN] = quat.multiply(
        quat.from_two_vectors(head_now, head_target), spine_q[:, NECK_COLUMN]
    )
    return char_waist, spine_q, hips, char_neck


def performer_legs(plan: SolverPlan, seg_q, points):
    """Performer hip, knee and ankle (N, 2, 3) and thigh orientations (N, 2, 4)."""
    p = plan.profile
    hips = points[:, WAIST, None] + quat.rotate(
        seg_q[:, WAIST, None], np.array([p.offsets["hip.L"], p.offsets["hip.R"]])
    )
    ankles = points[:, FOOT_L : FOOT_L + 2]
    # The character's knee rule (one rule for both bodies; better than the toes alone on
    # every CMU clip but the sitting one, which the quality bench scores and did not choose).
    bend = knee_directions(seg_q[:, WAIST], ankles - hips, seg_q[:, FOOT_L : FOOT_L + 2])
    sol = two_bone_ik(hips, ankles, p.segments["thigh"], p.segments["shank"], bend, softness=0.0)
    front = quat.unit(quat.cross(sol.middle - hips, sol.normal))
    # The thigh's reference frame: along -Z, front -Y (as the profile's landmarks are).
    thigh_q = quat.frame_rotation(DOWN, FORWARD, quat.unit(sol.middle - hips), front)
    return sol, thigh_q


def performer_arms(plan: SolverPlan, seg_q, points):
    """The performer's own arms (two-bone IK with its segment lengths)."""
    p = plan.profile
    shoulders = points[:, NECK, None] + quat.rotate(
        seg_q[:, NECK, None], np.array([p.offsets["shoulder.L"], p.offsets["shoulder.R"]])
    )
    wrists = points[:, HAND_L : HAND_L + 2]
    bend = elbow_directions(seg_q[:, NECK], wrists - shoulders)
    return two_bone_ik(
        shoulders, wrists, p.segments["upper_arm"], p.segments["forearm"], bend, softness=0.0
    )


def elbow_directions(chest_q: np.ndarray, shoulder_to_wrist: np.ndarray) -> np.ndarray:
    """Elbow bend directions (N, 2, 3), studio frame, from the chest and the arm axes."""
    local = quat.rotate_inverse(chest_q[:, None], shoulder_to_wrist) * LEFT_RIGHT_MIRROR
    out = swing_bend_direction(local, ELBOW_REFERENCE_AXIS, ELBOW_WHEN_HANGING, ELBOW_BEND)
    out = out * LEFT_RIGHT_MIRROR
    out[..., 2] -= ELBOW_DOWN_BIAS
    return quat.rotate(chest_q[:, None], out)


def knee_directions(pelvis_q, hip_to_ankle, foot_q):
    """Knee bend directions (N, 2, 3): the swing rule, leaned towards the toes."""
    local = quat.rotate_inverse(pelvis_q[:, None], hip_to_ankle)
    swing = swing_bend_direction(local, KNEE_REFERENCE_AXIS, KNEE_WHEN_HANGING, KNEE_BEND)
    # Knees over the feet: lean the knee towards where the toes point.
    toes = quat.rotate_inverse(pelvis_q[:, None], quat.rotate(foot_q, FORWARD))
    return quat.rotate(pelvis_q[:, None], swing + toes)


def fingers(plan: SolverPlan, frames: SensorSamples, rotations: np.ndarray) -> None:
    """Finger and jaw rotations in place, from the strain channels: ``rotations`` (N, B,
    4) world deltas (w, x, y, z) with the hands' already solved. Stateless (the plan
    only), so it may run apart from the solve, on another thread."""
    p = plan.profile
    channels = min(frames.strain.shape[1], len(p.strain_open))
    curl = strain_to_curl(
        frames.strain[:, :channels], p.strain_open[:channels], p.strain_closed[:channels]
    )
    angles = curl @ plan.curl_to_angle[:channels]
    world_local = quat.from_axis_angle(plan.strain_axes, angles)
    for bones, parents, columns in plan.strain_levels:
        rotations[:, bones] = quat.multiply(rotations[:, parents], world_local[:, columns])


def assemble(plan: SolverPlan, n, spine_q, arm_rot, leg_rot, hand_q, foot_q):
    """World delta rotations (N, B, 4) of every bone: the solver's, identity elsewhere."""
    solved = np.concatenate(
        (spine_q, arm_rot[0], arm_rot[1], hand_q, leg_rot[0], leg_rot[1], foot_q), axis=1
    )
    rotations = np.empty((n, plan.bone_count, 4))
    rotations[:] = quat.IDENTITY
    rotations[:, plan.assembly_bones] = solved[:, plan.assembly_sources]
    return rotations


def poles(solution) -> np.ndarray:
    """Pole points for constraint-driven rigs: out from the middle joint, in the plane."""
    reach = solution.end - solution.root
    length = np.sqrt(np.add.reduce(reach * reach, -1, keepdims=True))
    axis = reach / np.maximum(length, 1e-12)  # quat.unit, sharing the length
    offset = solution.middle - solution.root
    perpendicular = offset - np.add.reduce(offset * axis, -1, keepdims=True) * axis
    return solution.middle + quat.unit(perpendicular) * (length + 0.1)


def planted_feet(
    plan: SolverPlan, state: SolverState, ankles: np.ndarray, lift: np.ndarray, times: np.ndarray
) -> np.ndarray:
    """Performer feet on the floor (N, 2): low and slow (speed from the last frame)."""
    fl = plan.options.floor
    previous = ankles[:-1]
    prev_t = times[:-1]
    if state.last_ankles is not None:
        previous = np.concatenate((state.last_ankles[None], previous))
        prev_t = np.concatenate(([state.last_time], prev_t))
    else:
        previous = np.concatenate((ankles[:1], previous))
        prev_t = np.concatenate((times[:1] - 1.0, prev_t))
    dt = np.maximum(times - prev_t, 1e-6)
    speed = np.linalg.norm(ankles[..., :2] - previous[..., :2], axis=-1) / dt[:, None]
    state.last_ankles = ankles[-1].copy()
    state.last_time = float(times[-1])
    return (lift < fl.contact_height) & (speed < fl.contact_speed)


def performer_extremities(plan: SolverPlan, state: SolverState, frames: SensorSamples):
    """The performer's side of a frame: (segment orientations (N, 7, 4), points (N, 7, 3)
    with the waist and ankles filtered, palms (N, 2, 3), body points (N, 3, 3) (palm L,
    palm R, head relative to the neck base in the chest frame, filtered), the unfiltered
    ankles (N, 2, 3)). Metres, studio frame unless said."""
    seg_q, points = segments(plan, state, frames)
    chest, hand_q = seg_q[:, NECK], seg_q[:, HAND_L : HAND_L + 2]
    neck = points[:, NECK]
    palms = points[:, HAND_L : HAND_L + 2] + quat.rotate(hand_q, plan.perf_palm)
    body = quat.rotate_inverse(
        chest[:, None], np.concatenate((palms, points[:, HEAD, None]), axis=1) - neck[:, None]
    )
    raw_ankles = points[:, FOOT_L : FOOT_L + 2].copy()
    grounded, body = filtered(state, points, body, frames.times_s)
    points = points.copy()
    points[:, GROUNDED] = grounded
    return seg_q, points, palms, body, raw_ankles


def table_targets(plan: SolverPlan, tables: CorrespondenceTables, seg_q, points, body):
    """The character's extremity targets (N, 5, 3) (hand L, hand R, foot L, foot R, head;
    metres, each in its segment's frame): normalised on the performer, mapped by the
    tables, denormalised on the character."""
    n = len(seg_q)
    pelvis, waist = seg_q[:, WAIST], points[:, WAIST]
    relative = np.empty((n, 5, 3))
    relative[:, 0:2] = body[:, 0:2]
    relative[:, 2:4] = quat.rotate_inverse(
        pelvis[:, None], points[:, FOOT_L : FOOT_L + 2] - waist[:, None]
    )
    relative[:, 4] = body[:, 2]
    return plan.char_frames.denormalise(tables.evaluate(plan.perf_frames.normalise(relative)))


def ankle_targets(
    plan: SolverPlan,
    state: SolverState,
    times: np.ndarray,
    seg_q,
    char_waist,
    ankles,
    raw_ankles,
    mapped_feet,
):
    """The feet against the floor: (ankle targets (N, 2, 3) metres, floor weights (N, 2)
    in [0, 1], foot orientations (N, 2, 4), planted flags (N, 2)). Near the floor a
    target's height is the character's ankle height plus the scaled lift, the foot turns
    flat, a planted foot keeps its place, and no sole point goes below the floor."""
    p, opts = plan.profile, plan.options
    fl = opts.floor
    pelvis = seg_q[:, WAIST]
    targets = char_waist[:, None] + quat.rotate(pelvis[:, None], mapped_feet)
    lift = ankles[..., 2] - p.segments["ankle_height"]
    char_lift = lift * plan.leg_ratio
    floor_weight = 1.0 - smoothstep((char_lift - 0.5 * fl.floor_band) / fl.floor_band)
    floor_z = plan.ankle_height + np.maximum(char_lift, 0.0)
    targets[..., 2] += floor_weight * (floor_z - targets[..., 2])
    foot_q = flatten_on_floor(seg_q[:, FOOT_L : FOOT_L + 2], char_lift, fl.flat_band)
    # Contact from the unfiltered ankles: the filter's lag would plant a foot late.
    raw_lift = raw_ankles[..., 2] - p.segments["ankle_height"]
    planted = planted_feet(plan, state, raw_ankles, raw_lift, times)
    if opts.plant_feet:
        targets[..., :2] = state.planter(targets[..., :2], planted, times)
        targets[..., 2] = np.where(planted, plan.ankle_height, targets[..., 2])
    targets = keep_above_floor(targets, foot_q, plan.foot_points)
    return targets, floor_weight, foot_q, planted


def solve_legs(plan: SolverPlan, pelvis, hips, char_neck, targets, floor_weight, foot_q):
    """The legs: (solution, (upper, lower) rotations, hips head (N, 3), neck base (N, 3)),
    the hips and neck lowered (:func:`reach_drop`) where a foot on the floor is out of
    reach. Metres, studio frame."""
    hip_joints = hips[:, None] + quat.rotate(
        pelvis[:, None], plan.rest_limbs.leg.root - plan.hip_rest
    )
    drop = reach_drop(plan, hip_joints, targets, floor_weight)
    hips = hips - drop[:, None] * UP
    hip_joints = hip_joints - drop[:, None, None] * UP
    char_neck = char_neck - drop[:, None] * UP
    knee_dir = knee_directions(pelvis, targets - hip_joints, foot_q)
    upper, lower = plan.limb_lengths.leg
    asked = unsoftened_targets(
        hip_joints, targets, upper + lower, plan.options.softness, floor_weight
    )
    legs = two_bone_ik(hip_joints, asked, upper, lower, knee_dir, plan.options.softness)
    return legs, limb_rotations(legs, plan.rest_frames.leg), hips, char_neck


def unsoftened_targets(hip_joints, targets, total, softness: float, on_floor):
    """Ankle targets (N, 2, 3) moved along the hip-to-target line so that the soft IK's
    ease lands a foot on the floor (weight ``on_floor`` (N, 2)) on its target
    (:func:`..ik.unsoftened_distance`): a planted foot stays where it was planted while
    the hip passes over it with the leg nearly straight."""
    delta = targets - hip_joints
    distance = np.sqrt(np.einsum("nfi,nfi->nf", delta, delta))
    asked = unsoftened_distance(distance, total, softness, on_floor)
    scale = np.where(distance > 1e-9, asked / np.maximum(distance, 1e-9), 1.0)
    return hip_joints + delta * scale[..., None]


def solve_arms(
    plan: SolverPlan, seg_q, points, palms, spine_q, hips, char_neck, legs, leg_rot, mapped_hands
):
    """The arms: (solution, (upper, lower) rotations) reaching the palms' table targets
    (``mapped_hands`` (N, 2, 3), chest frame), refined against both bodies' landmarks."""
    opts = plan.options
    chest, hand_q = seg_q[:, NECK], seg_q[:, HAND_L : HAND_L + 2]
    palm_targets = char_neck[:, None] + quat.rotate(chest[:, None], mapped_hands)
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
    wrist_targets = palm_targets - quat.rotate(hand_q, plan.palm_offsets)
    shoulders = char_neck[:, None] + quat.rotate(
        chest[:, None], plan.rest_limbs.arm.root - plan.character.neck_base
    )
    elbow_dir = elbow_directions(chest, wrist_targets - shoulders)
    arms = two_bone_ik(shoulders, wrist_targets, *plan.limb_lengths.arm, elbow_dir, opts.softness)
    return arms, limb_rotations(arms, plan.rest_frames.arm)


def solve_tables(
    plan: SolverPlan,
    state: SolverState,
    tables: CorrespondenceTables,
    frames: SensorSamples,
    with_fingers: bool = True,
) -> CharacterPose:
    """The character's pose for N frames by the correspondence tables (``with_fingers``
    False leaves the finger and jaw bones unturned, for :func:`fingers` later). The
    stages, in order: the performer's extremities, the table targets, root and spine, the
    feet against the floor, the legs, the arms, then the assembled rotations."""
    seg_q, points, palms, body, raw_ankles = performer_extremities(plan, state, frames)
    mapped = table_targets(plan, tables, seg_q, points, body)
    char_waist, spine_q, hips, char_neck = root_and_spine(
        plan, seg_q, points[:, WAIST], mapped[:, 4]
    )
    ankles = points[:, FOOT_L : FOOT_L + 2]
    targets, floor_weight, foot_q, planted = ankle_targets(
        plan, state, frames.times_s, seg_q, char_waist, ankles, raw_ankles, mapped[:, 2:4]
    )
    legs, leg_rot, hips, char_neck = solve_legs(
        plan, seg_q[:, WAIST], hips, char_neck, targets, floor_weight, foot_q
    )
    arms, arm_rot = solve_arms(
        plan, seg_q, points, palms, spine_q, hips, char_neck, legs, leg_rot, mapped[:, 0:2]
    )
    hand_q = seg_q[:, HAND_L : HAND_L + 2]
    rotations = assemble(plan, len(frames), spine_q, arm_rot, leg_rot, hand_q, foot_q)
    if with_fingers:
        fingers(plan, frames, rotations)
    limbs = TwoBoneSolution(  # arms then legs, for one pole computation
        *(
            np.concatenate((a, b), axis=1)
            for a, b in ((arms.root, legs.root), (arms.middle, legs.middle), (arms.end, legs.end))
        ),
        None,
        None,
    )
    return CharacterPose(plan.character, rotations, hips, limbs.end, poles(limbs), planted)


def reach_drop(plan: SolverPlan, hip_joints, ankle_targets, on_floor):
    """How far (N,) metres to lower the hips so that every foot on the floor (weight
    ``on_floor`` (N, 2) in [0, 1]) is within ``plan.leg_reach_limit`` of its hip joint, at
    most ``reach_drop_fraction`` of the leg's length. Continuous in the targets and faded
    with the floor weight, so the hips never jump."""
    opts = plan.options
    if opts.reach_drop_fraction <= 0.0:
        return np.zeros(len(hip_joints))
    upper, lower = plan.limb_lengths.leg
    limit = plan.leg_reach_limit
    d = ankle_targets - hip_joints
    vertical = np.sqrt(np.maximum(limit * limit - d[..., 0] ** 2 - d[..., 1] ** 2, 0.0))
    need = np.clip(-vertical - d[..., 2], 0.0, opts.reach_drop_fraction * (upper + lower))
    return np.max(on_floor * need, axis=1)


def performer_landmarks(plan: SolverPlan, seg_q, points) -> np.ndarray:
    """The performer's touchable landmarks (N, K, 3) from its segments (pelvis, chest,
    head and the thighs of :func:`performer_legs`), metres, studio frame."""
    n = len(seg_q)
    perf_legs, perf_thigh = performer_legs(plan, seg_q, points)
    perf_origin = np.empty((n, 5, 3))
    perf_q = np.empty((n, 5, 4))
    perf_origin[:, :3] = points[:, [WAIST, NECK, HEAD]]
    perf_q[:, :3] = seg_q[:, [WAIST, NECK, HEAD]]
    perf_origin[:, 3:] = perf_legs.root
    perf_q[:, 3:] = perf_thigh
    seg = plan.touch_perf_seg
    return perf_origin[:, seg] + quat.rotate(perf_q[:, seg], plan.touch_perf_off)


def touch_slot_frames(plan: SolverPlan, rows, spine_q, hips, char_neck, legs, leg_rot):
    """The frames of the character's touch slots (:data:`.plan.CHARACTER_TOUCH_SLOTS`) at
    frames ``rows``: origins (len(rows), 8, 3) (each bone's head, metres, armature space)
    and rotations (len(rows), 8, 4) relative to rest (w, x, y, z), from the bones solved
    so far. A rest offset from a slot's bone head lands at ``origin + rotate(q, offset)``."""
    n = len(rows)
    chest_q, head_q = spine_q[rows, CHEST_COLUMN], spine_q[rows, HEAD_COLUMN]
    neck = char_neck[rows]
    chest_head = neck - quat.rotate(chest_q, plan.spine_offsets.neck)
    head_head = neck + quat.rotate(spine_q[rows, NECK_COLUMN], plan.spine_offsets.head)
    slot_origin = np.empty((n, 8, 3))
    slot_q = np.empty((n, 8, 4))
    slot_origin[:, 0], slot_q[:, 0] = hips[rows], spine_q[rows, HIPS_COLUMN]
    slot_origin[:, 1], slot_q[:, 1] = chest_head, chest_q
    slot_origin[:, 2], slot_q[:, 2] = head_head, head_q
    slot_origin[:, 3:5], slot_q[:, 3:5] = legs.root[rows], leg_rot[0][rows]
    slot_origin[:, 5:7] = chest_head[:, None] + quat.rotate(
        chest_q[:, None], plan.char_shoulder_offsets
    )
    slot_q[:, 5:7] = chest_q[:, None]
    slot_origin[:, 7] = head_head + quat.rotate(head_q, plan.jaw_offset)
    slot_q[:, 7] = head_q
    return slot_origin, slot_q


def character_landmarks(plan: SolverPlan, rows, spine_q, hips, char_neck, legs, leg_rot):
    """The character's touchable landmarks (len(rows), K, 3) at frames ``rows``, from the
    bones solved so far (metres, armature space)."""
    slot_origin, slot_q = touch_slot_frames(plan, rows, spine_q, hips, char_neck, legs, leg_rot)
    slot = plan.touch_char_slot
    return slot_origin[:, slot] + quat.rotate(slot_q[:, slot], plan.touch_char_off)


def keep_out_of_body(
    plan: SolverPlan, palm_targets, hand_q, spine_q, hips, char_neck, legs, leg_rot
):
    """The palm targets (N, 2, 3) moved out of the character's body volumes
    (:attr:`.plan.SolverPlan.body_volumes`, riding the solved hips, chest and thighs):
    for each volume in turn, the palm and its wrist are each pushed out to the wall along
    their radial line (:meth:`...common.body_volumes.BodyVolume.push_out`) and the
    larger push moves the palm target, so the hand comes out whole. A hand outside every
    volume keeps its target exactly. A touch is pushed too: a hand on the hip rests on
    the hip, not in it (the volumes follow the mesh's profile, so the push stops at the
    bone's surface; a plain cylinder as wide as the iliac crests had to spare touches)."""
    if not plan.body_volumes:
        return palm_targets
    rows = np.arange(len(palm_targets))
    origin, q = touch_slot_frames(plan, rows, spine_q, hips, char_neck, legs, leg_rot)
    palm_from_wrist = quat.rotate(hand_q, plan.palm_offsets)  # (N, 2, 3)
    targets = palm_targets
    for slot, volume in plan.body_volumes:
        o, r = origin[:, slot, None], q[:, slot, None]
        palm = quat.rotate_inverse(r, targets - o)
        wrist = quat.rotate_inverse(r, targets - palm_from_wrist - o)
        palm_push = volume.push_out(palm) - palm
        wrist_push = volume.push_out(wrist) - wrist
        larger = np.einsum("npi,npi->np", wrist_push, wrist_push) > np.einsum(
            "npi,npi->np", palm_push, palm_push
        )
        push = np.where(larger[..., None], wrist_push, palm_push)
        targets = targets + quat.rotate(r, push)
    return targets


def draw_to_landmarks(
    plan: SolverPlan,
    targets,
    gap,
    distance,
    strength,
    hand_q,
    spine_q,
    hips,
    char_neck,
    legs,
    leg_rot,
):
    """The palm targets (N, 2, 3) drawn towards the character's landmarks, from the
    performer's ``gap`` (N, K, 2, 3) and ``distance`` (N, K, 2) to each landmark and the
    pull ``strength`` (N, 2). Shares by inverse square distance, so the touched landmark
    alone decides at contact (no pull from its neighbours). The character's side is solved
    only at frames where a palm is in reach of something (most frames of a take touch
    nothing; a palm out of reach keeps its target exactly either way)."""
    near = np.flatnonzero((strength > 0.0).any(axis=1))
    if not len(near):
        return targets
    radius, scale = plan.options.contact_radius, plan.height_ratio
    from_wrist = plan.touch_from_wrist[None, :, None, None]
    targets = targets.copy()
    char_lm = character_landmarks(plan, near, spine_q, hips, char_neck, legs, leg_rot)
    gap, distance = gap[near], distance[near]
    wanted = char_lm[:, :, None] + gap * scale
    palm_shift = quat.rotate(hand_q[near], plan.palm_offsets)[:, None]
    wanted = wanted + np.where(from_wrist, palm_shift, 0.0)
    share = smoothstep(1.0 - distance / radius) / (distance * distance + 1e-8)
    share = share / np.maximum(share.sum(axis=1, keepdims=True), 1e-12)
    goal = np.sum(share[..., None] * wanted, axis=1)
    targets[near] = targets[near] + strength[near, :, None] * (goal - targets[near])
    return targets


def palm_to_palm(plan: SolverPlan, targets, palms):
    """Palm targets (N, 2, 3) moved, for palms near each other, symmetrically about their
    midpoint to the performer's palm gap scaled by the height ratio."""
    radius, scale = plan.options.contact_radius, plan.height_ratio
    gap = palms[:, 0] - palms[:, 1]
    weight = smoothstep(1.0 - np.linalg.norm(gap, axis=-1) / radius)[:, None]
    middle = 0.5 * (targets[:, 0] + targets[:, 1])
    wanted_l = middle + 0.5 * gap * scale
    wanted_r = middle - 0.5 * gap * scale
    targets = targets.copy()
    targets[:, 0] += weight * (wanted_l - targets[:, 0])
    targets[:, 1] += weight * (wanted_r - targets[:, 1])
    return targets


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
    """Draw each palm target towards the character's landmark the performer touches (a
    joint anchor: the wrist towards the joint, the palm following with the hand), then
    the palms towards each other: the targets (N, 2, 3)."""
    if len(plan.touch_perf_seg) == 0:
        return targets
    perf_lm = performer_landmarks(plan, seg_q, points)
    from_wrist = plan.touch_from_wrist[None, :, None, None]
    wrists = points[:, HAND_L : HAND_L + 2]  # the palms' wrists (not filtered either)
    reference = np.where(from_wrist, wrists[:, None], palms[:, None])
    gap = reference - perf_lm[:, :, None]  # (N, K, 2, 3)
    distance = np.sqrt(np.einsum("nkpi,nkpi->nkp", gap, gap))  # (N, K, 2)
    # Strength from the nearest landmark.
    opts = plan.options
    full = opts.contact_full_within
    strength = smoothstep((1.0 - distance.min(axis=1) / opts.contact_radius) / (1.0 - full))
    targets = draw_to_landmarks(
        plan, targets, gap, distance, strength, hand_q, spine_q, hips, char_neck, legs, leg_rot
    )
    return palm_to_palm(plan, targets, palms)


def solve_naive(
    plan: SolverPlan, state: SolverState, frames: SensorSamples, with_fingers: bool = True
) -> CharacterPose:
    """The baseline's pose for N frames: the performer's own joint angles copied onto the
    character, the root scaled by the height ratio (the state has no twist filter);
    ``with_fingers`` as for :func:`solve_tables`."""
    c = plan.character
    n = len(frames)
    seg_q, points = segments(plan, state, frames)
    chest = seg_q[:, NECK]
    hand_q = seg_q[:, HAND_L : HAND_L + 2]
    foot_q = seg_q[:, FOOT_L : FOOT_L + 2]
    wrists = quat.rotate_inverse(
        chest[:, None], points[:, HAND_L : HAND_L + 2] - points[:, NECK, None]
    )
    grounded, wrists = filtered(state, points, wrists, frames.times_s)
    points = points.copy()
    points[:, GROUNDED] = grounded
    points[:, HAND_L : HAND_L + 2] = points[:, NECK, None] + quat.rotate(chest[:, None], wrists)
    perf_arms = performer_arms(plan, seg_q, points)
    perf_legs, _ = performer_legs(plan, seg_q, points)
    arm_rot = limb_rotations(perf_arms, plan.perf_rest.arm)
    leg_rot = limb_rotations(perf_legs, plan.perf_rest.leg)
    char_waist = points[:, WAIST] * plan.height_ratio
    spine_q, hips, _neck = spine(plan, seg_q, char_waist)
    rotations = assemble(plan, n, spine_q, arm_rot, leg_rot, hand_q, foot_q)
    if with_fingers:
        fingers(plan, frames, rotations)
    pose = CharacterPose(
        c, rotations, hips, np.zeros((n, 4, 3)), np.zeros((n, 4, 3)), np.zeros((n, 2), bool)
    )
    # Targets and poles where the copied angles put the limbs (forward kinematics).
    heads = pose.bone_heads()
    chain = plan.limb_chains
    solved = TwoBoneSolution(
        heads[:, chain[:, 0]], heads[:, chain[:, 1]], heads[:, chain[:, 2]], None, None
    )
    pose.ik_targets = solved.end
    pose.ik_poles = poles(solved)
    return pose


def performer_values(plan: SolverPlan, frames: SensorSamples) -> np.ndarray:
    """The performer's normalised extremity values (N, 5, 3) for these samples,
    unfiltered and with a hold of their own (no state is read or changed)."""
    p = plan.profile
    hold = HoldLastValid(p.reference_sensor_positions(), p.sensor_orientations)
    positions, sensor_q = hold(frames)
    seg_q = p.segment_orientations(sensor_q)
    points = p.attention_points(positions, seg_q)
    chest, pelvis = seg_q[:, NECK], seg_q[:, WAIST]
    palms = points[:, HAND_L : HAND_L + 2] + quat.rotate(
        seg_q[:, HAND_L : HAND_L + 2], plan.perf_palm
    )
    relative = np.empty((len(frames), 5, 3))
    relative[:, 0:2] = quat.rotate_inverse(chest[:, None], palms - points[:, NECK, None])
    relative[:, 2:4] = quat.rotate_inverse(
        pelvis[:, None], points[:, FOOT_L : FOOT_L + 2] - points[:, WAIST, None]
    )
    relative[:, 4] = quat.rotate_inverse(chest, points[:, HEAD] - points[:, NECK])
    return plan.perf_frames.normalise(relative)
