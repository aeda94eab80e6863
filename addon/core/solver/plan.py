"""The solver's plan: everything both solve paths need that depends only on the performer
profile, the character and the options, computed once and then read-only.

A :class:`SolverPlan` is built by :func:`build_plan` from (profile, character, options).
The batch path (:mod:`.batch`, numpy arrays over N frames, the reference) reads its
array fields; the live path (:mod:`.live`, one frame on Python floats) reads the same
quantities converted to floats once, here, into a :class:`LivePlan` (``plan.live``, every
field named and documented). Neither path keeps
anything of its own: what changes from frame to frame is in :class:`.state.SolverState`,
the tables are passed in. Units: metres, radians; quaternions (w, x, y, z); Blender axes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Generic, NamedTuple, TypeVar

import numpy as np

from ....common import rotation_arrays as quat
from ....common.body_volumes import BodyVolume
from ..character import Character
from ..ik import RestLimb, reference_bend_direction, rest_limb
from ..normalise import AXIS_SIGNS, LimbFrames, character_limb_frames, performer_limb_frames
from ..profile import PerformerProfile
from .bends import LIMBS, bend_plane_normals
from .options import (
    DOWN,
    ELBOW_DOWN_BIAS,
    ELBOW_REFERENCE_AXIS,
    ELBOW_WHEN_HANGING,
    KNEE_REFERENCE_AXIS,
    KNEE_WHEN_HANGING,
    SIDES,
    TOUCH_LANDMARKS,
    RetargetOptions,
)

SPINE_ROLES = ("hips", "spine", "chest", "neck", "head")
"""The spine rotations' order in both paths (columns 0-4 of the solved rotations)."""

HIPS_COLUMN, SPINE_COLUMN, CHEST_COLUMN, NECK_COLUMN, HEAD_COLUMN = range(5)
"""Each spine bone's column in the solved spine rotations (:data:`SPINE_ROLES` order)."""

SPINE_STEP_BONES = np.array([0, 0, 1, 2])
"""The spine bones that turn each step waist -> hips -> spine -> chest -> neck."""

LEFT_RIGHT_MIRROR = np.array([[1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])
"""Left, right: the right side's rules are the left's mirrored in X."""

ELBOW_BEND = reference_bend_direction(ELBOW_REFERENCE_AXIS, ELBOW_WHEN_HANGING)
KNEE_BEND = reference_bend_direction(KNEE_REFERENCE_AXIS, KNEE_WHEN_HANGING)

PERFORMER_TOUCH_SEGMENTS = ("pelvis", "chest", "head", "thigh.L", "thigh.R")
CHARACTER_TOUCH_SLOTS = ("hips", "chest", "head", "thigh.L", "thigh.R", "shoulder.L", "shoulder.R")
CHARACTER_TOUCH_SLOTS += ("jaw",)


_Item = TypeVar("_Item")


@dataclass(frozen=True)
class ArmAndLeg(Generic[_Item]):
    """One quantity for the arms and for the legs (each holding left and right)."""

    arm: _Item
    leg: _Item


class RestJoints(NamedTuple):
    """A limb kind's rest joints, each (2, 3) metres for L, R, armature space: shoulder or
    hip, elbow or knee, wrist or ankle, and the unit bend-plane normal."""

    root: np.ndarray
    middle: np.ndarray
    end: np.ndarray
    normal: np.ndarray


class SegmentLengths(NamedTuple):
    """A limb kind's (upper, lower) bone lengths, each (2,) metres for L, R."""

    upper: np.ndarray
    lower: np.ndarray


class SpineOffsets(NamedTuple):
    """Head-to-head rest offsets (3,) metres up the character's spine: hips -> spine,
    spine -> chest, chest -> neck, neck -> head."""

    spine: np.ndarray
    chest: np.ndarray
    neck: np.ndarray
    head: np.ndarray


def _floats(array) -> list[tuple[float, ...]]:
    """Rows of a (K, D) array as tuples of floats."""
    array = np.asarray(array, dtype=float)
    return [tuple(row) for row in array.reshape(-1, array.shape[-1]).tolist()]


Vector = tuple[float, float, float]
"""Three Python floats (x, y, z); metres for points and offsets."""
Quaternion = tuple[float, float, float, float]
"""Four Python floats (w, x, y, z)."""
PerSide = tuple[_Item, _Item]
"""Two items, left then right (:data:`~.options.SIDES` order)."""


class RestLimbFloats(NamedTuple):
    """A :class:`~..ik.RestLimb` on floats: per side (L, R), the unit rest directions of
    the upper and lower bones, and the unit rest bend normal (armature space)."""

    bones: tuple[tuple[Vector, Vector], tuple[Vector, Vector]]
    normals: tuple[Vector, Vector]


class LimbFrameFloats(NamedTuple):
    """One extremity's normalisation frame (:class:`~..normalise.LimbFrames`) on floats:
    normalised = (relative - root) * sign / length, per axis."""

    root: Vector
    """Metres, in the extremity's reference frame (chest for hands and head, pelvis for
    feet): the shoulder or hip it hangs from, zero for the head."""
    signs: Vector
    """+-1 per axis: mirrors the right side onto the left (:data:`~..normalise.AXIS_SIGNS`)."""
    length: float
    """Metres: the limb's (or neck's) length."""


class FingerBone(NamedTuple):
    """A strain-driven bone (finger or jaw), in parent-first order."""

    bone: int
    parent: int
    axis: Vector | None
    """The unit hinge axis in armature space (the bone's rest local X), or None where the
    axis has no length (the bone then follows its parent, as the batch path's identity)."""
    bends: tuple[tuple[int, float], ...]
    """(strain channel, signed bend angle in radians at full curl) for each channel that
    bends this bone."""


class ForwardStep(NamedTuple):
    """One bone of the limbs' forward kinematics (parent first)."""

    bone: int
    parent: int
    """The parent bone, or -1 for a bone placed from the hips' head."""
    offset: Vector
    """Metres, armature space at rest: from the parent's head (or the hips' head) to this
    bone's head."""


@dataclass(frozen=True, slots=True)
class LivePlan:
    """The plan's quantities as Python floats, read by the live path (:mod:`.live`).

    Each field is the float copy of a :class:`SolverPlan` field or of a profile or
    character quantity, converted once here so that a live frame pays no numpy call for
    it. Per-side tuples are (left, right); units metres and radians; quaternions (w, x,
    y, z). "Performer" quantities are in the performer's segment frames, "character"
    ones in the character's armature space at rest.
    """

    # Sensors to segments (performer).
    mount_conjugates: tuple[Quaternion, ...]
    """Seven sensors (body order): the conjugate of each sensor's mounting orientation;
    segment orientation = sensor orientation * this."""
    sensor_offsets: tuple[Vector, ...]
    """Seven sensors: the sensor's position from its attention point, segment frame, m."""
    # Spine (character).
    spine_steps: tuple[Vector, ...]
    """Four rest offsets (m): waist -> hips head, hips -> spine, spine -> chest, chest ->
    neck (the spine bones turn them as :data:`SPINE_STEP_BONES`)."""
    head_offset: Vector
    """Neck head to head head at rest (m)."""
    neck_offset: Vector
    """Chest head to neck head at rest (m)."""
    # Bend rules (:mod:`.options`).
    elbow_axis: Vector
    """Unit :data:`~.options.ELBOW_REFERENCE_AXIS`, chest frame (the left arm's)."""
    elbow_bend: Vector
    """:data:`ELBOW_BEND`: the elbow's bend at the reference axis, chest frame."""
    elbow_down: float
    """:data:`~.options.ELBOW_DOWN_BIAS`: subtracted from the bend direction's Z."""
    knee_axis: Vector
    """Unit :data:`~.options.KNEE_REFERENCE_AXIS`, pelvis frame."""
    knee_bend: Vector
    """:data:`KNEE_BEND`: the knee's bend at the reference axis, pelvis frame."""
    # Tables: normalisation frames per extremity (hand L, hand R, foot L, foot R, head).
    perf_norm: tuple[LimbFrameFloats, ...]
    char_norm: tuple[LimbFrameFloats, ...]
    # Hands and feet.
    perf_palm: PerSide[Vector]
    """Performer palm from wrist (m), hand segment frame, per side."""
    palm_offsets: PerSide[Vector]
    """Character palm from wrist (m), rest, per side."""
    perf_ankle_height: float
    """The performer's ankle above the floor when standing (m)."""
    foot_points: PerSide[tuple[Vector, ...]]
    """Per side: the character's sole points (heel, sole, toe) from the ankle, rest (m)."""
    # Limbs (character).
    hip_offsets: PerSide[Vector]
    """Hip joints from the hips head at rest (m), per side."""
    shoulder_offsets: PerSide[Vector]
    """Shoulder joints from the neck base at rest (m), per side."""
    leg_lengths: PerSide[tuple[float, float]]
    """Per side (upper, lower) = (thigh, shin) lengths (m)."""
    arm_lengths: PerSide[tuple[float, float]]
    """Per side (upper, lower) = (upper arm, forearm) lengths (m)."""
    leg_reach_limit: PerSide[float]
    """Per side: :attr:`SolverPlan.leg_reach_limit` (m)."""
    rest_leg: RestLimbFloats
    rest_arm: RestLimbFloats
    # Limbs (performer).
    perf_hip_offsets: PerSide[Vector]
    """Performer hip joints from the waist point, pelvis frame (m), per side."""
    perf_shoulder_offsets: PerSide[Vector]
    """Performer shoulder joints from the neck base, chest frame (m), per side."""
    perf_arm_lengths: tuple[float, float]
    """The performer's (upper arm, forearm) (m)."""
    perf_leg_lengths: tuple[float, float]
    """The performer's (thigh, shank) (m)."""
    perf_rest_arm: RestLimbFloats
    perf_rest_leg: RestLimbFloats
    # Touches (:attr:`SolverPlan.touch_perf_seg` and the rest, K landmarks).
    touch_perf_seg: tuple[int, ...]
    touch_perf_off: tuple[Vector, ...]
    touch_char_slot: tuple[int, ...]
    touch_char_off: tuple[Vector, ...]
    touch_from_wrist: tuple[bool, ...]
    char_shoulder_offsets: PerSide[Vector]
    """Shoulder bone heads from the chest head at rest (m), per side."""
    jaw_offset: Vector
    """Jaw head from the head's head at rest (m)."""
    # Assembly and fingers.
    assembly: tuple[tuple[int, int], ...]
    """(bone, source column) pairs: :attr:`SolverPlan.assembly_bones` and ``_sources``."""
    strain_open: tuple[float, ...]
    """Per strain channel: the raw reading of the open hand (or closed jaw)."""
    strain_span: tuple[float, ...]
    """Per strain channel: closed minus open raw reading (zero gives numpy's inf or NaN)."""
    finger_bones: tuple[FingerBone, ...]
    # Forward kinematics of the naive baseline's limbs.
    limb_chains: tuple[tuple[int, int, int], ...]
    """:attr:`SolverPlan.limb_chains` as tuples."""
    limb_fk: tuple[ForwardStep, ...]
    """Forward kinematics of :attr:`limb_chains` and the bones between them and the hips."""
    # The body the palms are kept out of (:attr:`SolverPlan.body_volumes` as floats).
    body_volumes: tuple[
        tuple[int, Vector, Vector, float, tuple[Vector, Vector], tuple[float, ...], tuple], ...
    ]
    """(touch slot, start from the bone's head, axis, length, basis rows, stations, radii:
    one (a, b) pair per station) each."""


def _rest_floats(limb) -> RestLimbFloats:
    """A :class:`~..ik.RestLimb` as floats (see :class:`RestLimbFloats`)."""
    bones = tuple(tuple(_floats(side)) for side in limb.bones)
    return RestLimbFloats(bones, tuple(tuple(n[0]) for n in limb.normal.tolist()))


@dataclass(frozen=True)
class SolverPlan:
    """Everything precomputed (see the module docstring). Arrays are read-only.

    Geometry (character, armature space, metres): ``rest_limbs`` arm and leg
    :class:`RestJoints`; ``rest_frames`` arm and leg :class:`~..ik.RestLimb`;
    ``limb_lengths`` arm and leg :class:`SegmentLengths`; ``palm_offsets`` (2, 3) palm from
    wrist; ``leg_reach_limit`` (2,) metres, hip joint to ankle, beyond which a foot on the
    floor lowers the hips; ``spine_offsets`` the :class:`SpineOffsets`; ``spine_steps``
    (4, 3); ``foot_points`` (2, K, 3) sole points from the ankle; ``ankle_height``.
    Performer: ``perf_palm`` (2, 3); ``perf_rest`` arm and leg RestLimb of the performer's
    straight limbs (the naive baseline). Ratios: ``leg_ratio``, ``height_ratio``,
    ``waist_z_ratio``. Assembly: ``assembly_bones``/``assembly_sources`` (one gather,
    one scatter); strain: ``strain_levels`` [(bones, parents, column slice)],
    ``curl_to_angle`` (channels, columns) radians, ``strain_axes`` (columns, 3).
    Touches: ``touch_perf_seg``/``touch_perf_off``/``touch_char_slot``/``touch_char_off``
    (the touchable landmarks, then the hip and knee joints as anchors), ``touch_from_wrist``
    (K,) bool (an anchor measured from the wrist, not the palm),
    ``char_shoulder_offsets`` (2, 3), ``jaw_offset`` (3,). Limbs: ``limb_chains`` (4, 3)
    bone indices (upper, lower, end) of arm L, arm R, leg L, leg R. ``live``: the
    :class:`LivePlan`, the float copies the live path reads.
    """

    profile: PerformerProfile
    character: Character
    options: RetargetOptions
    perf_frames: LimbFrames
    char_frames: LimbFrames
    rest_limbs: ArmAndLeg[RestJoints]
    rest_frames: ArmAndLeg[RestLimb]
    limb_lengths: ArmAndLeg[SegmentLengths]
    leg_reach_limit: np.ndarray
    palm_offsets: np.ndarray
    perf_palm: np.ndarray
    hip_rest: np.ndarray
    spine_offsets: SpineOffsets
    spine_steps: np.ndarray
    waist_from_hips: np.ndarray
    leg_ratio: float
    height_ratio: float
    waist_z_ratio: float
    assembly_bones: np.ndarray
    assembly_sources: np.ndarray
    strain_levels: list
    curl_to_angle: np.ndarray
    strain_axes: np.ndarray
    foot_points: np.ndarray
    ankle_height: float
    touch_perf_seg: np.ndarray
    touch_perf_off: np.ndarray
    touch_char_slot: np.ndarray
    touch_char_off: np.ndarray
    touch_from_wrist: np.ndarray
    char_shoulder_offsets: np.ndarray
    jaw_offset: np.ndarray
    perf_rest: ArmAndLeg[RestLimb]
    limb_chains: np.ndarray
    body_volumes: tuple[tuple[int, BodyVolume], ...]
    live: LivePlan

    @property
    def bone_count(self) -> int:
        return len(self.character.bone_names)


def build_plan(
    profile: PerformerProfile, character: Character, options: RetargetOptions | None = None
) -> SolverPlan:
    """The plan for solving ``profile``'s sensors onto ``character`` with ``options``."""
    # Size-relative thresholds become metres for this performer (both paths read them).
    options = (options or RetargetOptions()).for_performer(profile.height)
    c, p = character, profile
    rest_limbs = ArmAndLeg(
        arm=_rest_joints(c, "elbow"),
        leg=_rest_joints(c, "knee"),
    )
    rest_frames = ArmAndLeg(arm=rest_limb(*rest_limbs.arm), leg=rest_limb(*rest_limbs.leg))
    limb_lengths = ArmAndLeg(
        arm=SegmentLengths(
            np.array([c.upper_arm(s) for s in SIDES]), np.array([c.forearm(s) for s in SIDES])
        ),
        leg=SegmentLengths(
            np.array([c.thigh(s) for s in SIDES]), np.array([c.shank(s) for s in SIDES])
        ),
    )
    spine_offsets = SpineOffsets(
        spine=c.head("spine") - c.head("hips"),
        chest=c.head("chest") - c.head("spine"),
        neck=c.head("neck") - c.head("chest"),
        head=c.head("head") - c.head("neck"),
    )
    waist_from_hips = c.waist - c.head("hips")
    spine_steps = np.array(
        [-waist_from_hips, spine_offsets.spine, spine_offsets.chest, spine_offsets.neck]
    )
    char_frames = character_limb_frames(c)
    assembly_bones, assembly_sources = _assembly(c)
    strain_levels, curl_to_angle, strain_axes = _strain(p, c, options)
    touches = _touches(p, c, options.touch_joint_anchors)
    perf_rest = _performer_rest_limbs(p, rest_limbs)
    fields = {
        "profile": p,
        "character": c,
        "options": options,
        "perf_frames": performer_limb_frames(p),
        "char_frames": char_frames,
        "rest_limbs": rest_limbs,
        "rest_frames": rest_frames,
        "limb_lengths": limb_lengths,
        "leg_reach_limit": _leg_reach_limit(c, limb_lengths, options),
        "palm_offsets": np.array([c.landmark(f"LM-palm.{s}") - c.head(f"hand.{s}") for s in SIDES]),
        "perf_palm": np.array([p.offsets[f"palm.{s}"] for s in SIDES]),
        "hip_rest": c.head("hips"),
        "spine_offsets": spine_offsets,
        "spine_steps": spine_steps,
        "waist_from_hips": waist_from_hips,
        "leg_ratio": float(char_frames.lengths[2:4].mean() / p.leg_length),
        "height_ratio": float(c.height / p.height),
        "waist_z_ratio": float(c.waist[2] / p.waist_height),
        "assembly_bones": assembly_bones,
        "assembly_sources": assembly_sources,
        "strain_levels": strain_levels,
        "curl_to_angle": curl_to_angle,
        "strain_axes": strain_axes,
        "foot_points": np.array([c.foot_points(s) for s in SIDES]),
        "ankle_height": float(c.ankle_height),
        **touches,
        "perf_rest": perf_rest,
        "limb_chains": _limb_chains(c),
        "body_volumes": _body_volumes(c),
    }
    fields["live"] = _live_plan(fields)
    for value in fields.values():
        _freeze(value)
    return SolverPlan(**fields)


def _rest_joints(c: Character, kind: str) -> RestJoints:
    """The rest joints of the L and R limbs of ``kind`` ("elbow" or "knee") and their bend
    planes: the rest bend's where it agrees with the anatomical direction, else the
    anatomical one (:func:`.bends.bend_plane_normals`, one rule for both paths)."""
    bones = LIMBS[kind][0]
    root, middle, end = (np.array([c.head(f"{bone}.{s}") for s in SIDES]) for bone in bones)
    return RestJoints(root, middle, end, bend_plane_normals(kind, root, middle, end))


def _freeze(value) -> None:
    """Make the arrays in a plan field read-only (a plan is shared, never changed)."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for item in dataclasses.fields(value):
            _freeze(getattr(value, item.name))
    elif isinstance(value, dict):
        for item in value.values():
            _freeze(item)
    elif isinstance(value, list | tuple):
        for item in value:
            _freeze(item)


def _assembly(c: Character) -> tuple[np.ndarray, np.ndarray]:
    """Which solved rotation each solver bone takes, as two index arrays (one gather and
    one scatter). Source columns: the spine (:data:`SPINE_ROLES`), then upper arm,
    forearm, hand, thigh, shin, foot (L, R)."""
    r = c.roles
    column = {role: i for i, role in enumerate(SPINE_ROLES)}
    for k, name in enumerate(("upper_arm", "forearm", "hand", "thigh", "shin", "foot")):
        for i, s in enumerate(SIDES):
            column[f"{name}.{s}"] = 5 + 2 * k + i
    # Shoulders turn with the chest, toes with their foot, the jaw with the head (the
    # strain channels bend the jaw afterwards).
    follows = {f"shoulder.{s}": "chest" for s in SIDES}
    follows.update({f"toe.{s}": f"foot.{s}" for s in SIDES})
    follows["jaw"] = "head"
    bones, sources = [], []
    for role in (*column, *follows):
        if role in r:
            bones.append(r[role])
            sources.append(column[follows.get(role, role)])
    return np.array(bones), np.array(sources)


def _strain(p: PerformerProfile, c: Character, options: RetargetOptions):
    """The strain-driven bones (fingers, jaw) batched by depth below the solver's bones,
    and the map from curl channels to signed bend angles, so a frame takes a few array
    calls. Returns (levels, curl_to_angle (channels, columns), hinge axes (columns, 3))."""
    solver_roles = {"hips", "spine", "chest", "neck", "head", "jaw"} | {
        f"{name}.{side}"
        for side in SIDES
        for name in ("shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
    }
    role_of_bone = {i: role for role, i in c.roles.items()}
    # Bones the solver does not set follow their parent, bent by a strain channel if one
    # drives them; in parent-first order.
    strain_bones = [
        (b, int(parent))
        for b, parent in enumerate(c.parents)
        if parent >= 0
        and (role_of_bone.get(b) not in solver_roles or role_of_bone.get(b) == "jaw")
        and b != c.roles["hips"]
    ]
    depth: dict[int, int] = {}
    for b, parent in strain_bones:
        depth[b] = depth.get(parent, 0) + 1
    # Columns in depth order, so that each level is a contiguous slice of them.
    bones = sorted(strain_bones, key=lambda bone: depth[bone[0]])
    column = {b: k for k, (b, _parent) in enumerate(bones)}
    levels = []
    for level in sorted(set(depth.values())):
        members = [k for k, (b, _p) in enumerate(bones) if depth[b] == level]
        levels.append(
            (
                np.array([bones[k][0] for k in members]),
                np.array([bones[k][1] for k in members]),
                slice(members[0], members[-1] + 1),
            )
        )
    channels = len(p.strain_open)
    angles = np.zeros((channels, len(bones)))
    for channel, bends in options.strain_map.bends.items():
        for role, full in bends:
            if channel < channels and role in c.roles and c.roles[role] in column:
                angles[channel, column[c.roles[role]]] = full * _bend_sign(c, role)
    # A bend about a bone's local X axis is a turn about that axis in armature space.
    rest = c.rest_orientations[[b for b, _p in bones]]
    return levels, angles, quat.rotate(rest, np.array([1.0, 0.0, 0.0]))


def _bend_sign(c: Character, role: str) -> float:
    """+1 or -1: the sense of a positive bend that closes a finger or opens the jaw (bone
    directions from joint heads, :meth:`..character.Character.pointing`)."""
    b = c.roles[role]
    rest = c.rest_orientations[b]
    vector = c.pointing(b)
    turned = quat.rotate(
        quat.multiply(
            quat.multiply(rest, quat.from_axis_angle(np.array([1.0, 0, 0]), 0.3)),
            quat.conjugate(rest),
        ),
        vector,
    )
    move = turned - vector
    if role == "jaw":
        return 1.0 if move[2] < 0 else -1.0  # the chin goes down
    side = role[-1]
    palm = c.landmark(f"LM-palm.{side}") - c.head(f"hand.{side}")
    hand_axis = c.pointing(c.roles[f"hand.{side}"])
    palm_side = quat.unit(palm - np.dot(palm, hand_axis) * hand_axis)
    return 1.0 if np.dot(move, palm_side) > 0 else -1.0


def _leg_reach_limit(
    c: Character, limb_lengths: ArmAndLeg[SegmentLengths], options: RetargetOptions
) -> np.ndarray:
    """Hip joint to ankle distance (2,) metres up to which the hips are never lowered: the
    soft IK's exact reach, or the rest stance's reach where that is longer (a rig that
    stands with straight legs must not crouch when the performer stands)."""
    upper, lower = limb_lengths.leg
    exact = (1.0 - options.softness) * (np.asarray(upper) + np.asarray(lower))
    rest = [np.linalg.norm(c.head(f"foot.{s}") - c.head(f"thigh.{s}")) for s in SIDES]
    return np.maximum(exact, np.array(rest))


def _touches(p: PerformerProfile, c: Character, joint_anchors: bool = True) -> dict:
    """Index arrays for the landmarks a palm can touch, on both bodies (and the hip and
    knee joints as anchors, with ``joint_anchors``)."""
    slot_of_bone = {
        c.roles[role]: i for i, role in enumerate(CHARACTER_TOUCH_SLOTS) if role in c.roles
    }
    perf_seg, perf_off, char_slot, char_off, from_wrist = [], [], [], [], []
    for name in TOUCH_LANDMARKS:
        if name not in p.landmarks or not c.has_landmark(name):
            continue
        segment, offset = p.landmarks[name]
        li = c.landmark_names.index(name)
        bone = int(c.landmark_bones[li])
        if segment not in PERFORMER_TOUCH_SEGMENTS or bone not in slot_of_bone:
            continue
        perf_seg.append(PERFORMER_TOUCH_SEGMENTS.index(segment))
        perf_off.append(offset)
        char_slot.append(slot_of_bone[bone])
        char_off.append(c.landmark_rest[li] - c.rest_heads[bone])
        from_wrist.append(False)
    # The hip and knee joints are correspondences too, referenced from the wrist (a joint
    # to a joint, scaled by the height ratio): a hand resting on the hip or the knee
    # nearer the joint than the surface landmark keeps its place relative to the joint.
    for side in SIDES if joint_anchors else ():
        thigh = f"thigh.{side}"
        if thigh not in c.roles or c.roles[thigh] not in slot_of_bone:
            continue
        for perf_joint, char_joint in (
            (np.zeros(3), np.zeros(3)),  # the hip joint: the thigh's origin
            (np.array([0.0, 0.0, -p.segments["thigh"]]), c.head(f"shin.{side}") - c.head(thigh)),
        ):
            perf_seg.append(PERFORMER_TOUCH_SEGMENTS.index(thigh))
            perf_off.append(perf_joint)
            char_slot.append(slot_of_bone[c.roles[thigh]])
            char_off.append(char_joint)
            from_wrist.append(True)
    r = c.roles
    chest = c.head("chest")
    return {
        "touch_perf_seg": np.array(perf_seg, dtype=int),
        "touch_perf_off": np.array(perf_off).reshape(-1, 3),
        "touch_char_slot": np.array(char_slot, dtype=int),
        "touch_char_off": np.array(char_off).reshape(-1, 3),
        "touch_from_wrist": np.array(from_wrist, dtype=bool),
        # Heads of the shoulder bones (from the chest head) and of the jaw (from the head).
        "char_shoulder_offsets": np.array(
            [
                c.rest_heads[r[f"shoulder.{s}"]] - chest if f"shoulder.{s}" in r else np.zeros(3)
                for s in SIDES
            ]
        ),
        "jaw_offset": c.rest_heads[r["jaw"]] - c.head("head") if "jaw" in r else np.zeros(3),
    }


def _body_volumes(c: Character) -> tuple[tuple[int, BodyVolume], ...]:
    """The character's body volumes on the bones the touch slots follow (hips, chest,
    thighs: :data:`CHARACTER_TOUCH_SLOTS`), each as (slot, the volume with its start
    relative to its bone's rest head): the slot's frame carries it as it carries the
    landmarks. A volume on any other bone (the lower back) is left out."""
    out = []
    for volume in c.body_volumes:
        bone = c.bone_names.index(volume.bone)
        roles = [role for role, b in c.roles.items() if b == bone]
        slots = [CHARACTER_TOUCH_SLOTS.index(r) for r in roles if r in CHARACTER_TOUCH_SLOTS]
        if not slots:
            continue
        local = dataclasses.replace(volume, start=volume.start - c.rest_heads[bone])
        out.append((slots[0], local))
    return tuple(out)


def _limb_chains(c: Character) -> np.ndarray:
    """Bone indices (4, 3): (upper, lower, end) of arm L, arm R, leg L, leg R."""
    r = c.roles
    return np.array(
        [
            [r[f"{upper}.{side}"], r[f"{lower}.{side}"], r[f"{end}.{side}"]]
            for upper, lower, end in (("upper_arm", "forearm", "hand"), ("thigh", "shin", "foot"))
            for side in SIDES
        ]
    )


def _performer_rest_limbs(
    p: PerformerProfile, rest_limbs: ArmAndLeg[RestJoints]
) -> ArmAndLeg[RestLimb]:
    """The performer's reference limbs hang straight; give them the character's rest bend
    planes so that "rest" on one body means "rest" on the other (the naive baseline)."""

    def hanging(lengths, roots, normal) -> RestLimb:
        upper, lower = (p.segments[name] for name in lengths)
        root = np.array([p.offsets[k] for k in roots])
        middle = root + upper * DOWN
        return rest_limb(root, middle, middle + lower * DOWN, normal)

    return ArmAndLeg(
        arm=hanging(("upper_arm", "forearm"), ("shoulder.L", "shoulder.R"), rest_limbs.arm.normal),
        leg=hanging(("thigh", "shank"), ("hip.L", "hip.R"), rest_limbs.leg.normal),
    )


def _live_plan(f: dict) -> LivePlan:
    """The plan's quantities as Python floats, for the live path (:mod:`.live`)."""
    p, c = f["profile"], f["character"]
    fk = _limb_forward_kinematics(c, f["limb_chains"].tolist())
    return LivePlan(
        mount_conjugates=tuple((q[0], -q[1], -q[2], -q[3]) for q in _floats(p.sensor_orientations)),
        sensor_offsets=tuple(_floats(p.sensor_positions)),
        spine_steps=tuple(_floats(f["spine_steps"])),
        head_offset=tuple(f["spine_offsets"].head.tolist()),
        neck_offset=tuple(f["spine_offsets"].neck.tolist()),
        elbow_axis=tuple(quat.unit(ELBOW_REFERENCE_AXIS).tolist()),
        elbow_bend=tuple(ELBOW_BEND.tolist()),
        elbow_down=float(ELBOW_DOWN_BIAS),
        knee_axis=tuple(quat.unit(KNEE_REFERENCE_AXIS).tolist()),
        knee_bend=tuple(KNEE_BEND.tolist()),
        perf_norm=_limb_frame_floats(f["perf_frames"]),
        char_norm=_limb_frame_floats(f["char_frames"]),
        perf_palm=tuple(_floats(f["perf_palm"])),
        palm_offsets=tuple(_floats(f["palm_offsets"])),
        perf_ankle_height=float(p.segments["ankle_height"]),
        foot_points=tuple(tuple(_floats(points)) for points in f["foot_points"]),
        hip_offsets=tuple(_floats(f["rest_limbs"].leg.root - f["hip_rest"])),
        shoulder_offsets=tuple(_floats(f["rest_limbs"].arm.root - c.neck_base)),
        leg_lengths=tuple(map(tuple, np.stack(f["limb_lengths"].leg, axis=-1).tolist())),
        arm_lengths=tuple(map(tuple, np.stack(f["limb_lengths"].arm, axis=-1).tolist())),
        leg_reach_limit=tuple(f["leg_reach_limit"].tolist()),
        rest_leg=_rest_floats(f["rest_frames"].leg),
        rest_arm=_rest_floats(f["rest_frames"].arm),
        perf_hip_offsets=tuple(tuple(p.offsets[f"hip.{side}"].tolist()) for side in SIDES),
        perf_shoulder_offsets=tuple(
            tuple(p.offsets[f"shoulder.{side}"].tolist()) for side in SIDES
        ),
        perf_arm_lengths=(float(p.segments["upper_arm"]), float(p.segments["forearm"])),
        perf_leg_lengths=(float(p.segments["thigh"]), float(p.segments["shank"])),
        perf_rest_arm=_rest_floats(f["perf_rest"].arm),
        perf_rest_leg=_rest_floats(f["perf_rest"].leg),
        touch_perf_seg=tuple(f["touch_perf_seg"].tolist()),
        touch_perf_off=tuple(_floats(f["touch_perf_off"])),
        touch_char_slot=tuple(f["touch_char_slot"].tolist()),
        touch_char_off=tuple(_floats(f["touch_char_off"])),
        touch_from_wrist=tuple(bool(v) for v in f["touch_from_wrist"]),
        char_shoulder_offsets=tuple(_floats(f["char_shoulder_offsets"])),
        jaw_offset=tuple(f["jaw_offset"].tolist()),
        assembly=tuple(
            zip(f["assembly_bones"].tolist(), f["assembly_sources"].tolist(), strict=True)
        ),
        strain_open=tuple(p.strain_open.tolist()),
        strain_span=tuple((p.strain_closed - p.strain_open).tolist()),
        finger_bones=_finger_bones(f),
        limb_chains=tuple(map(tuple, f["limb_chains"].tolist())),
        limb_fk=tuple(fk),
        body_volumes=tuple(
            (
                slot,
                tuple(v.start.tolist()),
                tuple(v.axis.tolist()),
                float(v.length),
                (tuple(v.basis[0].tolist()), tuple(v.basis[1].tolist())),
                tuple(v.stations.tolist()),
                tuple(map(tuple, v.radii.tolist())),
            )
            for slot, v in f["body_volumes"]
        ),
    )


def _limb_frame_floats(frames: LimbFrames) -> tuple[LimbFrameFloats, ...]:
    """A :class:`~..normalise.LimbFrames` per extremity as floats (five records)."""
    signs = AXIS_SIGNS.tolist()
    roots, lengths = frames.roots.tolist(), frames.lengths.tolist()
    return tuple(LimbFrameFloats(tuple(roots[e]), tuple(signs[e]), lengths[e]) for e in range(5))


def _finger_bones(f: dict) -> tuple[FingerBone, ...]:
    """The strain-driven bones in parent-first order, with their hinge and bends."""
    angles = f["curl_to_angle"]
    out = []
    for bones, parents, columns in f["strain_levels"]:
        for bone, parent, col in zip(
            bones.tolist(), parents.tolist(), range(columns.start, columns.stop), strict=True
        ):
            bends = tuple(
                (int(ch), float(angles[ch, col])) for ch in np.flatnonzero(angles[:, col])
            )
            # The unit hinge axis, divided as rotation_arrays.from_axis_angle divides it.
            axis = tuple(f["strain_axes"][col].tolist())
            length = float(np.linalg.norm(axis))
            unit_axis = tuple(a / length for a in axis) if length >= 1e-12 else None
            out.append(FingerBone(bone, parent, unit_axis, bends))
    return tuple(out)


def _limb_forward_kinematics(c: Character, chains) -> list[ForwardStep]:
    """Forward kinematics (:meth:`.pose.CharacterPose.bone_heads`) of the limb chains and
    the bones between them and the hips, parent first (see :class:`ForwardStep`)."""
    hips = c.roles["hips"]
    needed: set[int] = set()
    for bone in (b for chain in chains for b in chain):
        while bone not in needed:
            needed.add(bone)
            parent = int(c.parents[bone])
            if parent < 0 or bone == hips:
                break
            bone = parent
    fk = []
    for bone in sorted(needed):
        parent = int(c.parents[bone])
        if parent < 0 or bone == hips:
            offset = tuple((c.rest_heads[bone] - c.rest_heads[hips]).tolist())
            fk.append(ForwardStep(bone, -1, offset))
        else:
            offset = tuple((c.rest_heads[bone] - c.rest_heads[parent]).tolist())
            fk.append(ForwardStep(bone, parent, offset))
    return fk
