"""Lucy's skeleton in the neutral standing pose, computed from :mod:`rigs.lucy_proportions`.

Plain numpy, no bpy: the rig builder turns this into an armature, and the core and the
tests can read the same joint positions without Blender.

Frame: Blender axes, metres. Z up, soles on Z = 0, Lucy faces -Y, so her left side is +X.
Bones are given by head and tail (joint centres), a parent, and a ``z_axis`` hint: the
direction the bone's local Z axis should point (its roll), which fixes the axis a joint
bends about. Left-side bones end in ``.L``; the right side is the mirror image in X.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Final

import numpy as np

from .lucy_proportions import LAYOUT, LUCY, LucyProportions, RigLayoutChoices

Vector = tuple[float, float, float]

FINGERS: Final = ("thumb", "f_index", "f_middle", "f_ring", "f_pinky")
SIDES: Final = ("L", "R")
IK_FK_PROPERTY: Final = "ik_fk"
"""The custom property on each limb's IK control (``hand_ik.L``, ``foot_ik.R``, ...) that
switches the limb between IK (1.0: the constraints follow the control) and FK (0.0: the
bones' own rotations); the rig builder drives the constraints' influence from it, the bake
keys it and the live session sets it."""


@dataclass(frozen=True)
class BoneSpec:
    """One armature bone in the rest pose (metres, Blender axes)."""

    name: str
    head: Vector
    tail: Vector
    parent: str | None
    deform: bool
    z_axis: Vector  # direction for the bone's local Z axis (its roll)
    connected: bool = False

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.tail, self.head)))


@dataclass(frozen=True)
class LandmarkSpec:
    """A named point on Lucy's body surface, rigidly carried by ``bone`` (metres)."""

    name: str
    bone: str
    position: Vector


@dataclass(frozen=True)
class IKChainSpec:
    """A two-bone IK chain: ``tip_bone`` carries the constraint (chain of 2)."""

    tip_bone: str
    target: str
    pole: str
    orient_bone: str  # the hand or foot that copies the IK target's rotation


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _t(v) -> Vector:
    return (float(v[0]), float(v[1]), float(v[2]))


def _mirror_name(name: str) -> str:
    if name.endswith(".L"):
        return name[:-2] + ".R"
    if name.endswith(".R"):
        return name[:-2] + ".L"
    return name


def _mirror_vec(v: Vector) -> Vector:
    return (-v[0], v[1], v[2])


def mirror_bone(bone: BoneSpec) -> BoneSpec:
    """The right-side twin of a left-side bone (mirror in X)."""
    return replace(
        bone,
        name=_mirror_name(bone.name),
        head=_mirror_vec(bone.head),
        tail=_mirror_vec(bone.tail),
        parent=_mirror_name(bone.parent) if bone.parent else None,
        z_axis=_mirror_vec(bone.z_axis),
    )


@dataclass(frozen=True)
class LucyLayout:
    """The whole rest-pose skeleton: bones in parent-before-child order, landmarks, IK."""

    bones: tuple[BoneSpec, ...]
    landmarks: tuple[LandmarkSpec, ...]
    ik_chains: tuple[IKChainSpec, ...]

    def bone(self, name: str) -> BoneSpec:
        for b in self.bones:
            if b.name == name:
                return b
        raise KeyError(f"no bone named {name!r} in the Lucy layout")

    def landmark(self, name: str) -> LandmarkSpec:
        for lm in self.landmarks:
            if lm.name == name:
                return lm
        raise KeyError(f"no landmark named {name!r} in the Lucy layout")

    @property
    def deform_bones(self) -> tuple[BoneSpec, ...]:
        return tuple(b for b in self.bones if b.deform)

    @property
    def control_bones(self) -> tuple[BoneSpec, ...]:
        return tuple(b for b in self.bones if not b.deform)


def _pole_position(root: np.ndarray, middle: np.ndarray, end: np.ndarray, distance: float):
    """A point ``distance`` metres out from the middle joint, in the limb's bend plane."""
    axis = _unit(end - root)
    offset = middle - root
    return middle + _unit(offset - np.dot(offset, axis) * axis) * distance


def _finger_specs(
    hand_tail: np.ndarray, hand_dir: np.ndarray, palm_normal: np.ndarray
) -> list[BoneSpec]:
    """Left-hand fingers, three bones each, from the knuckle line.

    The hand hangs with the palm facing the thigh (``palm_normal``, -X for the left hand),
    so the knuckles are spread front (index, -Y) to back (pinky, +Y). Segment lengths are
    fractions of the finger part of the hand length, after human hand ratios.
    """
    finger_part = LUCY.hand.value - LAYOUT.palm_length
    across = _unit(np.cross(palm_normal, hand_dir))  # front-back across the knuckles
    # (offset across the knuckle line in metres, knuckle set-back along the hand,
    #  segment lengths as fractions of the finger part of the hand)
    table = {
        "f_index": (0.013, 0.004, (0.40, 0.28, 0.22)),
        "f_middle": (0.004, 0.0, (0.45, 0.31, 0.24)),
        "f_ring": (-0.005, 0.003, (0.42, 0.29, 0.22)),
        "f_pinky": (-0.013, 0.010, (0.33, 0.23, 0.19)),
    }
    specs: list[BoneSpec] = []
    # Fingers curl towards the palm about the knuckle axis; a little rest curl gives the
    # finger a natural look and a defined bend plane.
    for finger, (offset, setback, fractions) in table.items():
        start = hand_tail + across * offset - hand_dir * setback
        direction = hand_dir
        parent = "hand.L"
        for i, fraction in enumerate(fractions, start=1):
            direction = _unit(direction + palm_normal * 0.06)
            end = start + direction * fraction * finger_part
            name = f"{finger}.{i:02d}.L"
            specs.append(BoneSpec(name, _t(start), _t(end), parent, True, _t(-palm_normal), i > 1))
            start, parent = end, name
    # The thumb springs from the carpus, in front of the index, angled forward and in.
    start = hand_tail - hand_dir * (LAYOUT.palm_length * 0.75) + across * 0.016
    direction = _unit(hand_dir * 0.8 + across * 0.45 + palm_normal * 0.35)
    parent = "hand.L"
    for i, length in enumerate((0.026, 0.020, 0.017), start=1):
        end = start + direction * length
        name = f"thumb.{i:02d}.L"
        specs.append(BoneSpec(name, _t(start), _t(end), parent, True, _t(-palm_normal), i > 1))
        direction = _unit(direction + palm_normal * 0.08)
        start, parent = end, name
    return specs


def build_layout(body: LucyProportions = LUCY, choices: RigLayoutChoices = LAYOUT) -> LucyLayout:
    """Compute every bone, landmark and IK chain of the rig from the proportions."""
    p = body
    c = choices
    forward = np.array([0.0, -1.0, 0.0])
    back_axis = -forward
    up = np.array([0.0, 0.0, 1.0])

    hip_z = p.hip_height.value
    pelvis_top = hip_z + c.pelvis_length
    lumbar_top = pelvis_top + c.lumbar_length
    neck_base_z = c.neck_base_height
    skull_base_z = neck_base_z + c.neck_length
    vertex_z = p.stature.value
    chin_z = vertex_z - p.head_chin_to_vertex.value

    bones: list[BoneSpec] = [
        BoneSpec("root", (0, 0, 0), (0, 0.25, 0), None, False, (0, 0, 1)),
        BoneSpec(
            "torso", (0, 0.0, hip_z + 0.03), (0, 0.18, hip_z + 0.03), "root", False, (0, 0, 1)
        ),
        BoneSpec("hips", (0, 0, hip_z), (0, 0.005, pelvis_top), "torso", True, _t(forward)),
        BoneSpec(
            "spine",
            (0, 0.005, pelvis_top),
            (0, 0.0, lumbar_top),
            "hips",
            True,
            _t(forward),
            connected=True,
        ),
        BoneSpec(
            "chest",
            (0, 0.0, lumbar_top),
            (0, 0.005, neck_base_z),
            "spine",
            True,
            _t(forward),
            connected=True,
        ),
        BoneSpec(
            "neck",
            (0, 0.005, neck_base_z),
            (0, 0.0, skull_base_z),
            "chest",
            True,
            _t(forward),
            connected=True,
        ),
        BoneSpec(
            "head",
            (0, 0.0, skull_base_z),
            (0, 0.0, vertex_z),
            "neck",
            True,
            _t(forward),
            connected=True,
        ),
        # The mandible hinges below and in front of the skull base and runs down and
        # forward to the chin (a prognathic face).
        BoneSpec(
            "jaw",
            (0, -0.012, skull_base_z + 0.012),
            (0, -0.082, chin_z + 0.008),
            "head",
            True,
            (0, 0, -1),
        ),
    ]

    left: list[BoneSpec] = []
    shoulder = np.array([p.shoulder_width.value / 2, 0.0, p.shoulder_height.value])
    left.append(
        BoneSpec(
            "shoulder.L", (0.018, -0.02, neck_base_z - 0.008), _t(shoulder), "chest", True, _t(up)
        )
    )
    s, b = c.arm_hang_spread, c.elbow_rest_bend
    upper_dir = _unit([np.sin(s), np.sin(b / 2), -np.cos(s) * np.cos(b / 2)])
    fore_dir = _unit([np.sin(s) * 0.4, -np.sin(b / 2), -np.cos(b / 2)])
    elbow = shoulder + upper_dir * p.upper_arm.value
    wrist = elbow + fore_dir * p.forearm.value
    # Arm bones bend about their local X axis; Z points to the front of the limb.
    left.append(BoneSpec("upper_arm.L", _t(shoulder), _t(elbow), "shoulder.L", True, _t(forward)))
    left.append(
        BoneSpec(
            "forearm.L", _t(elbow), _t(wrist), "upper_arm.L", True, _t(forward), connected=True
        )
    )
    hand_dir = fore_dir
    palm_normal = np.array([-1.0, 0.0, 0.0])  # left palm faces the thigh
    hand_tail = wrist + hand_dir * c.palm_length
    left.append(
        BoneSpec(
            "hand.L", _t(wrist), _t(hand_tail), "forearm.L", True, _t(-palm_normal), connected=True
        )
    )
    left.extend(_finger_specs(hand_tail, hand_dir, palm_normal))

    hip = np.array([p.hip_joint_spacing.value / 2, 0.0, hip_z])
    k = c.knee_rest_bend
    thigh_dir = _unit([0.0, -np.sin(k / 2), -np.cos(k / 2)])
    shin_dir = _unit([0.0, np.sin(k / 2), -np.cos(k / 2)])
    knee = hip + thigh_dir * p.thigh.value
    ankle = knee + shin_dir * p.shank.value
    heel_y = ankle[1] + c.heel_behind_ankle
    toe_tip = np.array([ankle[0], heel_y - p.foot_length.value, 0.008])
    ball = toe_tip + np.array([0.0, c.ball_of_foot_from_toe_tip, 0.004])
    left.append(BoneSpec("thigh.L", _t(hip), _t(knee), "hips", True, _t(forward)))
    left.append(
        BoneSpec("shin.L", _t(knee), _t(ankle), "thigh.L", True, _t(forward), connected=True)
    )
    left.append(BoneSpec("foot.L", _t(ankle), _t(ball), "shin.L", True, _t(up), connected=True))
    left.append(BoneSpec("toe.L", _t(ball), _t(toe_tip), "foot.L", True, _t(up), connected=True))

    # IK controls carry the hand's and foot's rest orientation, so copying their rotation
    # leaves the rest pose unchanged. Poles sit in each limb's rest bend plane, behind the
    # elbow and in front of the knee: Blender's IK then keeps the elbow or knee in the
    # plane through the pole in any pose, the same rule the core's analytic IK uses.
    elbow_pole = _pole_position(shoulder, elbow, wrist, 0.30)
    knee_pole = _pole_position(hip, knee, ankle, 0.35)
    left.append(BoneSpec("hand_ik.L", _t(wrist), _t(hand_tail), "root", False, _t(-palm_normal)))
    left.append(
        BoneSpec(
            "elbow_pole.L",
            _t(elbow_pole),
            _t(elbow_pole + up * 0.06),
            "root",
            False,
            _t(back_axis),
        )
    )
    left.append(BoneSpec("foot_ik.L", _t(ankle), _t(ball), "root", False, _t(up)))
    left.append(
        BoneSpec(
            "knee_pole.L", _t(knee_pole), _t(knee_pole + up * 0.06), "root", False, _t(forward)
        )
    )

    for spec in left:
        bones.append(spec)
    for spec in left:
        bones.append(mirror_bone(spec))

    # Landmarks: where a hand or foot touches the body surface.
    face_front_y = -0.095
    left_landmarks = [
        LandmarkSpec("LM-shoulder.L", "shoulder.L", _t(shoulder + np.array([-0.005, -0.01, 0.03]))),
        LandmarkSpec("LM-hip.L", "hips", (p.hip_width.value / 2, 0.0, hip_z + 0.075)),
        LandmarkSpec("LM-knee.L", "thigh.L", _t(knee + np.array([0.0, -0.03, 0.01]))),
        LandmarkSpec(
            "LM-palm.L",
            "hand.L",
            _t(wrist + hand_dir * (c.palm_length * 0.6) + palm_normal * 0.012),
        ),
        LandmarkSpec("LM-sole.L", "foot.L", (float(ankle[0]), float(ankle[1] - 0.045), 0.0)),
    ]
    landmarks = [
        LandmarkSpec("LM-head_top", "head", (0.0, 0.005, vertex_z)),
        LandmarkSpec("LM-face", "head", (0.0, face_front_y, skull_base_z + 0.035)),
        LandmarkSpec("LM-chin", "jaw", (0.0, -0.09, chin_z)),
        LandmarkSpec("LM-chest", "chest", (0.0, -0.085, lumbar_top + 0.02)),
    ]
    landmarks += left_landmarks
    landmarks += [
        LandmarkSpec(_mirror_name(lm.name), _mirror_name(lm.bone), _mirror_vec(lm.position))
        for lm in left_landmarks
    ]

    ik = []
    for side in SIDES:
        ik.append(
            IKChainSpec(f"forearm.{side}", f"hand_ik.{side}", f"elbow_pole.{side}", f"hand.{side}")
        )
        ik.append(
            IKChainSpec(f"shin.{side}", f"foot_ik.{side}", f"knee_pole.{side}", f"foot.{side}")
        )
    return LucyLayout(tuple(bones), tuple(landmarks), tuple(ik))


LUCY_LAYOUT: Final = build_layout()
"""The layout the shipped rig is built from."""
