# URL form: bvh://path/to/clip.bvh?scale=0.056444&speed=1|max&drop_first=auto|0|1
"""BVH files as performers: parse, forward kinematics, virtual sensors, calibration.

The parser is pure (text in, :class:`BvhClip` out) and reports malformed input with the
file name and line number. Any rotation channel order is honoured per joint (the Daz
conversion of the CMU database uses Z X Y below the root, the others Z Y X), line endings
may be CRLF. Joints of the three CMU conversions in ``shared/data/mocap`` (MotionBuilder
"mb2", 3ds Max "max", Daz/Poser "daz") are recognised by name and mapped to the seven
attention points; the clip is turned into Blender axes (BVH Y up, +Z forward becomes Z up,
-Y forward), turned about Z so the performer starts facing -Y, moved so the first frame's
waist is above the origin, and lifted so the floor (estimated from the feet) is Z = 0.

``scale`` is metres per BVH unit (default by conversion: 0.056444 for CMU ASF units,
0.01 for the Daz centimetres). ``drop_first`` skips frame 1, which is a T-pose or rest
pose in the mb2 and Daz conversions (``auto`` does that for them).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from ...common import rotation_arrays as rot
from ...common.body import (
    BODY_POINTS,
    PERFORMER_HEIGHT_RANGE_M,
    POINT_COUNT,
    STRAIN_CHANNEL_COUNT,
    STRAIN_CHANNELS,
    SensorSamples,
    anatomical_landmarks,
)
from ...common.files import FileReadError, read_regular_bytes
from ...common.urls import DeviceUrl, UrlError
from .base import GroundTruth, Performer, as_times
from .body import BodyDimensions, landmarks_from_segments, make_profile, sensors_from_segments

URL_FORM: Final = "bvh://path/to/clip.bvh?scale=0.056444&speed=1|max&drop_first=auto|0|1"

CMU_UNIT_M: Final = 0.056444  # (1/0.45) inch: CMU ASF length unit in metres

# Roles -> joint names (left side; the right side by the ``right`` rule of each map).
JOINT_MAPS: Final = {
    "mb2": {
        "waist": "Hips",
        "chest": "Spine1",
        "neck": "Neck",
        "head": "Head",
        "shoulder": "LeftArm",
        "elbow": "LeftForeArm",
        "wrist": "LeftHand",
        "fingers": "LeftHandIndex1",
        "hip": "LeftUpLeg",
        "knee": "LeftLeg",
        "ankle": "LeftFoot",
        "toe": "LeftToeBase",
    },
    "max": {
        "waist": "Hips",
        "chest": "Chest2",
        "neck": "lowerneck",
        "head": "Head",
        "shoulder": "LeftShoulder",
        "elbow": "LeftElbow",
        "wrist": "LeftWrist",
        "fingers": "LFingers",
        "hip": "LeftHip",
        "knee": "LeftKnee",
        "ankle": "LeftAnkle",
        "toe": "LeftToe",
    },
    "daz": {
        "waist": "hip",
        "chest": "chest",
        "neck": "neck",
        "head": "head",
        "shoulder": "lShldr",
        "elbow": "lForeArm",
        "wrist": "lHand",
        "fingers": "lMid1",
        "hip": "lThigh",
        "knee": "lShin",
        "ankle": "lFoot",
        "toe": "lFoot/end",
    },
}
_SIDED: Final = ("shoulder", "elbow", "wrist", "fingers", "hip", "knee", "ankle", "toe")


def _right_name(name: str) -> str:
    for left, right in (("Left", "Right"), ("lhand", "rhand"), ("LF", "RF"), ("l", "r")):
        if name.startswith(left):
            return right + name[len(left) :]
    raise ValueError(f"no right-side rule for joint {name!r}")


class BvhError(ValueError):
    """A malformed BVH file; the message names the file and line."""


@dataclass
class BvhJoint:
    name: str
    parent: int  # index into BvhClip.joints, -1 for the root
    offset: np.ndarray  # BVH units, parent frame
    channels: tuple[str, ...]
    channel_start: int  # column of the first channel in the motion data


@dataclass
class BvhClip:
    """A parsed BVH file: joints (End Sites included as ``<parent>/end``) and motion."""

    path: str
    joints: list[BvhJoint]
    frame_time_s: float
    motion: np.ndarray  # (frames, channels) raw channel values (units, degrees)
    names: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.names = {j.name: i for i, j in enumerate(self.joints)}


def parse_bvh(text: str, path: str = "<bvh>") -> BvhClip:
    """Parse BVH text. Raises :class:`BvhError` naming ``path`` and the line on error."""
    lines = text.splitlines()
    joints: list[BvhJoint] = []
    stack: list[int] = []
    channel_count = 0
    i = 0

    def fail(line_no: int, why: str) -> BvhError:
        return BvhError(f"{path}:{line_no + 1}: {why}")

    def next_line() -> tuple[int, list[str]]:
        nonlocal i
        while i < len(lines):
            words = lines[i].split()
            i += 1
            if words:
                return i - 1, words
        raise fail(len(lines) - 1, "unexpected end of file in HIERARCHY")

    n, words = next_line()
    if words[0] != "HIERARCHY":
        raise fail(n, f"expected HIERARCHY, got {words[0]!r}")
    pending: BvhJoint | None = None
    while True:
        n, words = next_line()
        key = words[0]
        if key in ("ROOT", "JOINT"):
            if (key == "ROOT") != (not stack and not joints):
                raise fail(n, f"{key} in the wrong place")
            if len(words) < 2:
                raise fail(n, f"{key} without a joint name")
            parent = stack[-1] if stack else -1
            pending = BvhJoint(" ".join(words[1:]), parent, np.zeros(3), (), channel_count)
        elif key == "End" and len(words) > 1 and words[1] == "Site":
            if not stack:
                raise fail(n, "End Site outside a joint")
            pending = BvhJoint(joints[stack[-1]].name + "/end", stack[-1], np.zeros(3), (), -1)
        elif key == "{":
            if pending is None:
                raise fail(n, "'{' without a ROOT, JOINT or End Site before it")
            joints.append(pending)
            stack.append(len(joints) - 1)
            pending = None
        elif key == "}":
            if not stack:
                raise fail(n, "unbalanced '}'")
            stack.pop()
            if not stack:
                break
        elif key == "OFFSET":
            if not stack:
                raise fail(n, "OFFSET outside a joint")
            try:
                offset = np.array([float(w) for w in words[1:4]])
            except ValueError:
                raise fail(n, f"OFFSET needs three numbers, got {words[1:]}") from None
            if offset.shape != (3,):
                raise fail(n, f"OFFSET needs three numbers, got {words[1:]}")
            joints[stack[-1]].offset = offset
        elif key == "CHANNELS":
            if not stack:
                raise fail(n, "CHANNELS outside a joint")
            try:
                count = int(words[1])
            except (IndexError, ValueError):
                raise fail(n, "CHANNELS needs a count") from None
            names = tuple(words[2:])
            valid = {f"{a}{k}" for a in "XYZ" for k in ("position", "rotation")}
            if len(names) != count or not set(names) <= valid:
                raise fail(n, f"CHANNELS {count} with names {list(names)}")
            joint = joints[stack[-1]]
            joint.channels = names
            joint.channel_start = channel_count
            channel_count += count
        else:
            raise fail(n, f"unexpected {key!r} in HIERARCHY")
    n, words = next_line()
    if words[0] != "MOTION":
        raise fail(n, f"expected MOTION, got {words[0]!r}")
    n, words = next_line()
    if words[0] != "Frames:" or len(words) != 2 or not words[1].isdigit():
        raise fail(n, "expected 'Frames: <count>'")
    frames = int(words[1])
    n, words = next_line()
    if words[:2] != ["Frame", "Time:"] or len(words) != 3:
        raise fail(n, "expected 'Frame Time: <seconds>'")
    try:
        frame_time = float(words[2])
    except ValueError:
        raise fail(n, f"Frame Time {words[2]!r} is not a number") from None
    if not frame_time > 0:
        raise fail(n, f"Frame Time must be positive, got {frame_time}")
    data_lines = [ln for ln in lines[i:] if ln.strip()]
    if len(data_lines) < frames:
        raise fail(len(lines) - 1, f"Frames: {frames} but only {len(data_lines)} data lines")
    try:
        motion = np.array(" ".join(data_lines[:frames]).split(), dtype=float)
    except ValueError:
        motion = None
    if motion is None or motion.size != frames * channel_count:
        # Find the first bad line for the message.
        for k in range(len(lines) - i):
            words = lines[i + k].split()
            if not words:
                continue
            try:
                values = [float(w) for w in words]
            except ValueError:
                raise fail(i + k, "motion data is not numeric") from None
            if len(values) != channel_count:
                raise fail(i + k, f"motion line has {len(values)} values, expected {channel_count}")
        raise fail(len(lines) - 1, "motion data does not match the channel count")
    return BvhClip(path, joints, frame_time, motion.reshape(frames, channel_count))


def read_bvh(path: str) -> BvhClip:
    """Read and parse a BVH file (any line endings): a regular file of at most
    :data:`MAX_BVH_BYTES` (a FIFO or a device is refused, never read)."""
    try:
        data = read_regular_bytes(path, "BVH file", MAX_BVH_BYTES)
    except FileReadError as err:
        raise BvhError(str(err)) from None
    text = data.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")
    return parse_bvh(text, path)


MAX_BVH_BYTES = 256 << 20
"""The largest BVH read (256 MiB): CMU's longest clips are a few tens of megabytes."""


# Blender axes from BVH axes (Y up, +Z forward): +90 degrees about X.
_TO_BLENDER = rot.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.pi / 2)


def forward_kinematics(clip: BvhClip, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions (F, J, 3) metres and rotations (F, J, 4) (w, x, y, z) of every
    frame, in Blender axes (not yet turned or moved)."""
    frames = clip.motion.shape[0]
    count = len(clip.joints)
    positions = np.zeros((frames, count, 3))
    rotations = np.zeros((frames, count, 4))
    axes = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}
    for j, joint in enumerate(clip.joints):
        local_q = np.broadcast_to(rot.IDENTITY, (frames, 4))
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        for c, channel in enumerate(joint.channels):
            values = clip.motion[:, joint.channel_start + c]
            axis = channel[0]
            if channel.endswith("rotation"):
                local_q = rot.multiply(local_q, rot.from_axis_angle(axes[axis], np.radians(values)))
            elif joint.parent < 0:
                translation[:, "XYZ".index(axis)] += values
            else:
                translation[:, "XYZ".index(axis)] = values
        if joint.parent < 0:
            positions[:, j] = translation * scale
            rotations[:, j] = local_q
        else:
            parent_q = rotations[:, joint.parent]
            positions[:, j] = positions[:, joint.parent] + rot.rotate(parent_q, translation * scale)
            rotations[:, j] = rot.multiply(parent_q, local_q)
    # Change of basis: v_b = C v, R_b = C R C^-1.
    positions = rot.rotate(_TO_BLENDER, positions)
    rotations = rot.multiply(rot.multiply(_TO_BLENDER, rotations), rot.conjugate(_TO_BLENDER))
    return positions, rotations


def rest_positions(clip: BvhClip, scale: float) -> np.ndarray:
    """Joint positions (J, 3) metres, Blender axes, with every rotation zero."""
    out = np.zeros((len(clip.joints), 3))
    for j, joint in enumerate(clip.joints):
        parent = out[joint.parent] if joint.parent >= 0 else 0.0
        out[j] = parent + joint.offset * scale
    return rot.rotate(_TO_BLENDER, out)


def detect_conversion(clip: BvhClip) -> str:
    """Which CMU conversion the skeleton is ("mb2", "max" or "daz") by its joint names."""
    for name, mapping in JOINT_MAPS.items():
        wanted = set(mapping.values())
        wanted |= {_right_name(mapping[r]) for r in _SIDED}
        if wanted <= set(clip.names):
            return name
    raise BvhError(
        f"{clip.path}: skeleton not recognised; expected the joints of one of the CMU "
        f"conversions {', '.join(JOINT_MAPS)} (e.g. mb2: {', '.join(JOINT_MAPS['mb2'].values())})"
    )


def _unit_mistake(path: str, stature: float, scale: float) -> str:
    """The error for a skeleton of an impossible stature, naming the likely unit mistake."""
    low, high = PERFORMER_HEIGHT_RANGE_M
    guesses = {"centimetres": 0.01, "millimetres": 0.001, "inches": 0.0254}
    guesses |= {"CMU ASF units": CMU_UNIT_M, "metres": 1.0}
    fits = [
        f"{unit} (scale={value:g}: {stature / scale * value:.2f} m)"
        for unit, value in guesses.items()
        if low <= stature / scale * value <= high and abs(value - scale) > 1e-12
    ]
    hint = f"; the file is probably in {' or '.join(fits)}" if fits else ""
    return (
        f"{path}: the performer would be {stature:.2f} m tall at scale={scale:g} metres per "
        f"BVH unit, outside {low:g}-{high:g} m: wrong units{hint} ({URL_FORM})"
    )


_DEFAULT_CONTACT_M: Final = {"palm": 0.05, "face": 0.08, "knee": 0.08, "hip": 0.08}


class BvhPerformer(Performer):
    """A BVH clip played through virtual sensors at the seven attention points."""

    def __init__(
        self,
        path: str,
        scale: float | None = None,
        speed: float | None = 1.0,
        drop_first: bool | None = None,
        source: str = "",
    ) -> None:
        clip = read_bvh(path)
        self.clip = clip
        self.conversion = detect_conversion(clip)
        if scale is None:
            scale = 0.01 if self.conversion == "daz" else CMU_UNIT_M
        if not scale > 0:
            raise ValueError(
                f"bvh scale must be positive metres per unit, got {scale} ({URL_FORM})"
            )
        if drop_first is None:
            drop_first = self.conversion in ("mb2", "daz")
        self.scale = scale
        self.source = source or f"bvh://{path}"
        self.rate_hz = 1.0 / clip.frame_time_s
        self.realtime = speed is not None
        self.speed = speed
        mapping = dict(JOINT_MAPS[self.conversion])
        self.roles: dict[str, int] = {}
        for role, name in mapping.items():
            if role in _SIDED:
                self.roles[f"{role}.L"] = clip.names[name]
                self.roles[f"{role}.R"] = clip.names[_right_name(name)]
            else:
                self.roles[role] = clip.names[name]
        positions, rotations = forward_kinematics(clip, scale)
        if drop_first and len(positions) > 1:
            positions, rotations = positions[1:], rotations[1:]
        self.frames = len(positions)
        self.duration_s = self.frames / self.rate_hz
        rest = rest_positions(clip, scale)
        # Turn so the first frame's hip line points to +X (facing -Y), centre the waist.
        r = self.roles
        left = positions[0, r["hip.L"]] - positions[0, r["hip.R"]]
        heading = -np.arctan2(left[1], left[0])
        turn = rot.from_axis_angle(np.array([0.0, 0.0, 1.0]), heading)
        positions = rot.rotate(turn, positions)
        rotations = rot.multiply(turn, rotations)
        positions[..., :2] -= positions[0, r["waist"], :2]
        feet = [r["ankle.L"], r["ankle.R"], r["toe.L"], r["toe.R"]]
        ends = [i for i, j in enumerate(clip.joints) if j.name.endswith("/end")]
        foot_ends = [
            e for e in ends if clip.joints[e].parent in (r["toe.L"], r["toe.R"], *feet[:2])
        ]
        lowest = positions[:, feet + foot_ends, 2].min(axis=1)
        positions[..., 2] -= np.percentile(lowest, 2.0)
        self.positions = positions
        self.rotations = rot.positive_w(rotations)
        self._calibrate(rest)

    def _calibrate(self, rest: np.ndarray) -> None:
        r = self.roles
        clip = self.clip
        ankle_z = self.positions[:, [r["ankle.L"], r["ankle.R"]], 2]
        ankle_height = float(np.percentile(ankle_z, 5.0))
        head_end = clip.names.get(clip.joints[r["head"]].name + "/end")
        head_top = rest[head_end] if head_end is not None else rest[r["head"]]
        stature = float(head_top[2] - rest[r["ankle.L"], 2] + ankle_height)
        toe_len = float(np.linalg.norm((rest[r["toe.L"]] - rest[r["ankle.L"]])[:2]))
        foot_length = max(toe_len * 1.3, 0.1 * stature)

        def length(a: str, b: str) -> float:
            return float(np.linalg.norm(rest[r[b]] - rest[r[a]]))

        low, high = PERFORMER_HEIGHT_RANGE_M
        if not low <= stature <= high:
            raise BvhError(_unit_mistake(clip.path, stature, self.scale))
        h = stature
        self.dims = BodyDimensions(
            height=h,
            upper_arm=length("shoulder.L", "elbow.L"),
            forearm=length("elbow.L", "wrist.L"),
            hand=2.0 * length("wrist.L", "fingers.L"),
            thigh=length("hip.L", "knee.L"),
            shank=length("knee.L", "ankle.L"),
            ankle_height=ankle_height,
            foot_length=foot_length,
            shoulder_half_width=float(abs(rest[r["shoulder.L"], 0] - rest[r["neck"], 0])),
            hip_half_spacing=float(abs(rest[r["hip.L"], 0] - rest[r["waist"], 0])),
            trunk=float(rest[r["neck"], 2] - rest[r["waist"], 2]),
            neck=float(np.linalg.norm(rest[r["head"]] - rest[r["neck"]])),
            head=float(head_top[2] - rest[r["head"], 2]),
        )
        # Reference pose: the rest skeleton with the arms hanging straight down.
        self.reference_rotation = {}
        offsets = {"head": rest[r["head"]] - rest[r["neck"]]}
        for side, sign in (("L", 1.0), ("R", -1.0)):
            arm_dir = rest[r[f"wrist.{side}"]] - rest[r[f"shoulder.{side}"]]
            hang = rot.from_two_vectors(arm_dir, np.array([0.0, 0.0, -1.0]))
            self.reference_rotation[f"hand.{side}"] = hang
            palm = 0.5 * (rest[r[f"fingers.{side}"]] - rest[r[f"wrist.{side}"]])
            palm_ref = rot.rotate(hang, palm) + np.array([-sign * 0.012 * h, 0.0, 0.0])
            offsets[f"shoulder.{side}"] = rest[r[f"shoulder.{side}"]] - rest[r["neck"]]
            offsets[f"hip.{side}"] = rest[r[f"hip.{side}"]] - rest[r["waist"]]
            offsets[f"palm.{side}"] = palm_ref
            offsets[f"heel.{side}"] = np.array([0.0, 0.25 * foot_length, -ankle_height])
            offsets[f"toe.{side}"] = np.array([0.0, -0.75 * foot_length, -ankle_height])
        self.offsets = offsets
        # The shared anatomical rule on this skeleton's own joints (the hip landmark
        # from the hip joint, not from the root; the knee from the thigh's real length).
        landmarks = anatomical_landmarks(
            h,
            head_top=head_top - rest[r["head"]],
            shoulders={s: offsets[f"shoulder.{s}"] for s in "LR"},
            hips={s: offsets[f"hip.{s}"] for s in "LR"},
            palms={s: offsets[f"palm.{s}"] for s in "LR"},
            thigh=self.dims.thigh,
            ankle_height=ankle_height,
            foot_length=foot_length,
        )
        for side in ("L", "R"):
            knee = rest[r[f"knee.{side}"]] - rest[r[f"hip.{side}"]]
            landmarks[f"LM-knee.{side}"] = (
                "thigh." + side,
                knee + np.array([0.0, -0.028 * h, 0.006 * h]),
            )
        self.landmark_offsets = landmarks
        identity = rot.IDENTITY
        self.sensor_offsets = {
            point: {
                "position_offset": np.zeros(3),
                "orientation_offset": self.reference_rotation.get(point, identity),
            }
            for point in BODY_POINTS
        }

    # ----------------------------------------------------------------------------------

    def calibration(self) -> dict:
        """The performer profile derived from the BVH skeleton (see :mod:`.base`)."""
        profile = make_profile(
            name=os.path.basename(self.clip.path),
            source=self.source,
            dims=self.dims,
            sensor_offsets=self.sensor_offsets,
            landmark_offsets=self.landmark_offsets,
            offsets=self.offsets,
            strain_open=np.zeros(STRAIN_CHANNEL_COUNT),
            strain_closed=np.ones(STRAIN_CHANNEL_COUNT),
            strain_channels=STRAIN_CHANNELS,
        )
        profile["bvh"] = {"conversion": self.conversion, "scale": self.scale}
        return profile

    def _frame_state(self, times: np.ndarray):
        """Interpolated joint positions (N, J, 3) and rotations (N, J, 4) at ``times``."""
        index = np.clip(times * self.rate_hz, 0.0, self.frames - 1)
        i0 = np.floor(index).astype(int)
        i1 = np.minimum(i0 + 1, self.frames - 1)
        u = index - i0
        pos = self.positions[i0] + (self.positions[i1] - self.positions[i0]) * u[:, None, None]
        q = rot.slerp(self.rotations[i0], self.rotations[i1], u[:, None])
        return pos, q

    def _segments(self, times: np.ndarray):
        pos, q = self._frame_state(times)
        r = self.roles
        origins = {
            "pelvis": pos[:, r["waist"]],
            "chest": pos[:, r["neck"]],
            "head": pos[:, r["head"]],
        }
        orientations = {
            "pelvis": q[:, r["waist"]],
            "chest": q[:, r["chest"]],
            "head": q[:, r["head"]],
        }
        for side in ("L", "R"):
            origins[f"hand.{side}"] = pos[:, r[f"wrist.{side}"]]
            orientations[f"hand.{side}"] = rot.multiply(
                q[:, r[f"wrist.{side}"]], rot.conjugate(self.reference_rotation[f"hand.{side}"])
            )
            origins[f"thigh.{side}"] = pos[:, r[f"hip.{side}"]]
            orientations[f"thigh.{side}"] = q[:, r[f"hip.{side}"]]
            origins[f"shin.{side}"] = pos[:, r[f"knee.{side}"]]
            orientations[f"shin.{side}"] = q[:, r[f"knee.{side}"]]
            origins[f"foot.{side}"] = pos[:, r[f"ankle.{side}"]]
            orientations[f"foot.{side}"] = q[:, r[f"ankle.{side}"]]
        return origins, orientations, pos

    def sample(self, times_s) -> SensorSamples:
        """Exact virtual sensor samples at ``times_s`` (N,) seconds (clamped to the clip)."""
        times = as_times(times_s)
        origins, orientations, _ = self._segments(times)
        positions, quats = sensors_from_segments(origins, orientations, self.sensor_offsets)
        n = len(times)
        strain = np.zeros((n, STRAIN_CHANNEL_COUNT))
        return SensorSamples(times, positions, quats, np.ones((n, POINT_COUNT), bool), strain)

    def ground_truth(self, times_s, contact_m: dict[str, float] | None = None) -> GroundTruth:
        """Landmarks, joints and contacts at ``times_s``. A hand touches a landmark where
        the palm is closer than ``contact_m`` (metres; keys palm, face, knee, hip)."""
        times = as_times(times_s)
        thresholds = dict(_DEFAULT_CONTACT_M) | (contact_m or {})
        origins, orientations, pos = self._segments(times)
        landmarks = landmarks_from_segments(origins, orientations, self.landmark_offsets)
        joints = {role: pos[:, index] for role, index in self.roles.items()}

        def near(a: str, b: str, limit: float) -> np.ndarray:
            return np.linalg.norm(landmarks[a] - landmarks[b], axis=-1) < limit

        contacts = {"LM-palm.L~LM-palm.R": near("LM-palm.L", "LM-palm.R", thresholds["palm"])}
        for side in ("L", "R"):
            palm = f"LM-palm.{side}"
            contacts[f"{palm}~LM-face"] = near(palm, "LM-face", thresholds["face"])
            contacts[f"{palm}~LM-knee.{side}"] = near(palm, f"LM-knee.{side}", thresholds["knee"])
            contacts[f"{palm}~LM-hip.{side}"] = near(palm, f"LM-hip.{side}", thresholds["hip"])
            ankle = joints[f"ankle.{side}"]
            speed = np.zeros(len(times))
            if len(times) > 1:
                step = np.linalg.norm(np.diff(ankle[:, :2], axis=0), axis=-1)
                speed[1:] = step / np.maximum(np.diff(times), 1e-9)
                speed[0] = speed[1]
            # Thresholds for a 1.70 m performer, scaled to this one's stature.
            k = self.dims.height / 1.70
            low = ankle[:, 2] < self.dims.ankle_height + 0.03 * k
            contacts[f"foot.{side}~floor"] = low & (speed < 0.25 * k)
        return GroundTruth(times, landmarks, joints, contacts)


def open_bvh(url: DeviceUrl) -> BvhPerformer:
    """The performer of a parsed ``bvh://FILE?...`` URL (see :data:`URL_FORM`)."""
    if not url.target:
        raise UrlError(f"{url.text}: bvh URL without a file path ({URL_FORM})")
    kwargs: dict = {}
    for key in url.params:
        if key == "scale":
            kwargs["scale"] = url.number("scale", 0.0, URL_FORM)
        elif key == "speed":
            kwargs["speed"] = url.number_or("speed", "max", URL_FORM)
        elif key == "drop_first":
            value = url.choice("drop_first", "auto", ("auto", "0", "1"), URL_FORM)
            kwargs["drop_first"] = None if value == "auto" else value == "1"
        else:
            raise UrlError(f"{url.text}: unknown bvh parameter {key!r} ({URL_FORM})")
    return BvhPerformer(url.target, source=url.text, **kwargs)
