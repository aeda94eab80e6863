# URL form: sim://<motion>?height=1.70&arm=1.0&leg=1.0&shoulders=1.0&seed=0&speed=1|max
#           &loops=N&noise=1.0&neck_noise_deg=0&dropout=0&mount=worn|points
"""Simulated performers: a parametric human (:mod:`.body`) doing scripted motions.

Motions (``MOTIONS``): calisthenics, clap, hands_to_face, hands_on_head, hands_on_knees,
hands_on_hips, arms_spread, arms_overhead, walk_in_place, step, turn, calibration. Each is a loop of
key poses; contacts in the key poses are exact on the performer's own body (a palm on
its own face, knee, hip, or the other palm), so the ground truth knows the contact frames.

Sensors carry realistic noise: position 1 mm and orientation 0.3 degrees (standard
deviation, ``noise`` scales both), white per frame, deterministic for a seed and frame;
``neck_noise_deg`` adds uniform noise of up to that many degrees to the neck sensor (the
turning-drift test); ``dropout`` marks that fraction of sensor readings invalid (their
values are NaN); ``mount=points`` puts every sensor on its attention point (zero position
offsets; the default ``worn`` mounts them a few centimetres off, as on a suit). Native
rate 60 Hz. Motions loop endlessly unless ``loops`` is given.

``calibration`` performs the calibration sequence (``addon/core/calibration.py``
STEPS): twelve key poses, each held 1.5 s with 1 s moves between (30 s a loop), the
fingers and mouth closed while the arms hang (key 1) and open while spread (key 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ...common import rotation_arrays as rot
from ...common.body import (
    BODY_POINTS,
    POINT_COUNT,
    STRAIN_CHANNEL_COUNT,
    STRAIN_CHANNELS,
    SensorSamples,
)
from ...common.urls import DeviceUrl, UrlError
from .base import GroundTruth, Performer, as_times
from .body import (
    BodyDimensions,
    bone_rotation,
    landmarks_from_segments,
    make_profile,
    sensors_from_segments,
    two_bone_positions,
)

URL_FORM: Final = (
    "sim://<motion>?height=1.70&arm=1.0&leg=1.0&shoulders=1.0&seed=0&speed=1|max"
    "&loops=N&noise=1.0&neck_noise_deg=0&dropout=0&mount=worn|points"
)

RATE_HZ: Final = 60.0
_NOISE_TABLE_FRAMES: Final = 4096

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Key:
    """One key pose: hand poses, trunk, hold and move times (seconds)."""

    left: str = "rest"
    right: str = "rest"
    squat: float = 0.0  # waist lowered by this fraction of the leg length
    lean: float = 0.0  # forward lean of the pelvis, radians
    hold: float = 0.6  # seconds held (contacts are exact while held)
    move: float = 0.6  # seconds to blend to the next key
    curl: float | None = None  # finger curl and mouth opening 0..1 (None: slow waves)


@dataclass(frozen=True)
class Step:
    """A foot lifted at ``start`` and put down at ``end`` (s) where the body will stand."""

    side: str
    start: float
    end: float
    lift: float  # peak ankle lift, fraction of stature
    forward: float = 0.0  # where it lands, forward of the start, fraction of stature
    inward: float = 0.0  # where it lands, towards the midline, fraction of stature


def _keys(*keys: Key) -> tuple[Key, ...]:
    return keys


MOTIONS: Final = {
    "clap": _keys(
        Key("rest", "rest", hold=0.4),
        Key("front", "front", hold=0.1, move=0.25),
        Key("clap", "clap", hold=0.15, move=0.25),
        Key("front", "front", hold=0.1, move=0.25),
        Key("clap", "clap", hold=0.15, move=0.25),
        Key("front", "front", hold=0.1, move=0.25),
        Key("clap", "clap", hold=0.15, move=0.5),
    ),
    "hands_to_face": _keys(
        Key("rest", "rest", hold=0.4),
        Key("face", "rest", hold=0.6, move=0.8),
        Key("rest", "rest", hold=0.3),
        Key("rest", "face", hold=0.6, move=0.8),
    ),
    "hands_on_head": _keys(
        Key("rest", "rest", hold=0.4),
        Key("head_top", "rest", hold=0.6, move=0.8),
        Key("rest", "rest", hold=0.3),
        Key("rest", "head_top", hold=0.6, move=0.8),
    ),
    "hands_on_knees": _keys(
        Key("rest", "rest", hold=0.4, move=1.0),
        Key("knee", "knee", squat=0.12, lean=-1.0, hold=0.8, move=1.0),
    ),
    "hands_on_hips": _keys(
        Key("rest", "rest", hold=0.4, move=0.8),
        Key("hip", "hip", hold=0.8, move=0.8),
    ),
    "arms_spread": _keys(
        Key("rest", "rest", hold=0.4, move=0.9),
        Key("spread", "spread", hold=0.6, move=0.9),
    ),
    "arms_overhead": _keys(
        Key("rest", "rest", hold=0.4, move=1.0),
        Key("overhead", "overhead", hold=0.6, move=1.0),
    ),
    "calisthenics": _keys(
        Key("rest", "rest", hold=0.2, move=0.7),
        Key("spread", "spread", hold=0.1, move=0.7),
        Key("overhead", "overhead", hold=0.1, move=0.7),
        Key("spread", "spread", hold=0.1, move=0.7),
        Key("rest", "rest", squat=0.15, hold=0.2, move=0.7),
        Key("front", "front", squat=0.0, hold=0.2, move=0.7),
    ),
    "walk_in_place": _keys(
        Key("swing_fwd", "swing_back", hold=0.05, move=0.45),
        Key("swing_back", "swing_fwd", hold=0.05, move=0.45),
    ),
    "step": _keys(Key("rest", "rest", hold=4.0, move=0.0)),
    # The calibration sequence (addon/core/calibration.py STEPS), each pose held 1.5 s.
    "calibration": _keys(
        Key("hang", "hang", hold=1.5, move=1.0),  # reference pose
        Key("hang", "hang", hold=1.5, move=1.0, curl=1.0),  # arms hanging (fists, mouth open)
        Key("spread_straight", "spread_straight", hold=1.5, move=1.0, curl=0.0),
        Key("shoulder", "shoulder", hold=1.5, move=1.0),
        Key("face", "face", hold=1.5, move=1.0),
        Key("clap", "clap", hold=1.5, move=1.0),
        Key("opposite_shoulder", "opposite_shoulder", hold=1.5, move=1.0),
        Key("hip", "hip", hold=1.5, move=1.0),
        Key("knee", "knee", squat=0.12, lean=-1.0, hold=1.5, move=1.0),
        Key("head_top", "head_top", hold=1.5, move=1.0),
        Key("hang", "hang", hold=1.5, move=1.0),  # feet together
        Key("hang", "hang", squat=0.05, hold=1.5, move=1.0),  # one step
    ),
    "turn": _keys(Key("front", "front", hold=8.0, move=0.0)),
}

# Which key poses put a palm on which landmark (``None``: the other palm).
_CONTACT_POSES: Final = {
    "clap": None,
    "face": "LM-face",
    "head_top": "LM-head_top",
    "knee": "LM-knee.{side}",
    "hip": "LM-hip.{side}",
    "shoulder": "LM-shoulder.{side}",
    "opposite_shoulder": "LM-shoulder.{other}",
}


def _steps(motion: str) -> tuple[tuple[Step, ...], float]:
    """Foot steps of a motion and how far forward its body centre travels (fraction H)."""
    if motion == "walk_in_place":
        return (Step("L", 0.0, 0.45, 0.10), Step("R", 0.5, 0.95, 0.10)), 0.0
    if motion == "step":
        return (
            Step("L", 0.3, 0.9, 0.05, forward=0.18),
            Step("R", 1.2, 1.8, 0.05, forward=0.18),
            Step("L", 2.2, 2.8, 0.05, forward=0.0),
            Step("R", 3.1, 3.7, 0.05, forward=0.0),
        ), 0.18
    if motion == "calibration":
        # Feet together for key 10 and the left foot one step forward for key 11, put
        # down while moving into the key; the loop ends with both feet back in place.
        starts = np.cumsum([0.0] + [k.hold + k.move for k in MOTIONS[motion]])
        together, step, end = starts[10], starts[11], starts[12]
        return (
            Step("L", together - 1.0, together - 0.55, 0.02, inward=0.025),
            Step("R", together - 0.5, together - 0.05, 0.02, inward=0.025),
            Step("L", step - 1.0, step - 0.55, 0.03, forward=0.12),
            Step("R", step - 0.5, step - 0.05, 0.02),
            Step("L", end - 0.95, end - 0.1, 0.03),
        ), 0.0
    if motion == "turn":
        steps = []
        for i in range(8):
            side = "L" if i % 2 == 0 else "R"
            start = 0.2 + i * 0.95
            steps.append(Step(side, start, start + 0.5, 0.03))
        return tuple(steps), 0.0
    return (), 0.0


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _pitch(angle: np.ndarray) -> np.ndarray:
    """Forward lean by ``angle`` radians (the top moves towards -Y): about +X."""
    return rot.from_axis_angle(_X, angle)


def _yaw(angle: np.ndarray) -> np.ndarray:
    return rot.from_axis_angle(_Z, angle)


def _hand_orientation(fingers: np.ndarray, palm_normal: np.ndarray, side: str) -> np.ndarray:
    """Hand rotation from the reference pose (fingers down, palm to the thigh).

    Both frames are right-handed bases (palm x fingers, palm normal, fingers)."""
    ref_palm = -_X if side == "L" else _X
    current = rot.from_matrix(
        np.stack(
            (
                rot.unit(np.cross(palm_normal, fingers)),
                rot.unit(palm_normal),
                rot.unit(fingers),
            ),
            axis=-1,
        )
    )
    reference = rot.from_matrix(np.stack((np.cross(ref_palm, -_Z), ref_palm, -_Z), axis=-1))
    return rot.multiply(current, rot.conjugate(reference))


class SimPerformer(Performer):
    """A simulated human of any size and limb ratios doing one of :data:`MOTIONS`."""

    def __init__(
        self,
        motion: str,
        height: float = 1.70,
        arm: float = 1.0,
        leg: float = 1.0,
        shoulders: float = 1.0,
        seed: int = 0,
        speed: float | None = 1.0,
        loops: int | None = None,
        noise: float = 1.0,
        neck_noise_deg: float = 0.0,
        dropout: float = 0.0,
        mount: str = "worn",
        source: str = "",
    ) -> None:
        if motion not in MOTIONS:
            raise ValueError(
                f"unknown sim motion {motion!r}: expected one of {', '.join(sorted(MOTIONS))} "
                f"({URL_FORM})"
            )
        if mount not in ("worn", "points"):
            raise ValueError(f"sim mount must be worn or points, got {mount!r} ({URL_FORM})")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"sim dropout must be in [0, 1), got {dropout} ({URL_FORM})")
        self.motion = motion
        self.dims = BodyDimensions.from_height(height, arm=arm, leg=leg, shoulders=shoulders)
        self.keys = MOTIONS[motion]
        self.steps, self.travel = _steps(motion)
        self.period_s = float(sum(k.hold + k.move for k in self.keys))
        self.rate_hz = RATE_HZ
        self.realtime = speed is not None
        self.speed = speed
        self.duration_s = None if loops is None else loops * self.period_s
        self.source = source or f"sim://{motion}?height={height}&seed={seed}"
        rng = np.random.default_rng(seed)
        h = self.dims.height
        # Where each sensor sits on its segment and how it is mounted (arbitrary, fixed).
        position_offsets = {
            "waist": [0.0, 0.07 * h, 0.02 * h],
            "neck": [0.0, 0.05 * h, -0.02 * h],
            "head": [0.0, 0.0, 0.13 * h],
            "hand.L": [0.018 * h, 0.0, -0.03 * h],
            "hand.R": [-0.018 * h, 0.0, -0.03 * h],
            "foot.L": [0.0, -0.04 * h, 0.0],
            "foot.R": [0.0, -0.04 * h, 0.0],
        }
        if mount == "points":  # sensors on their attention points (turned all the same)
            position_offsets = {point: [0.0, 0.0, 0.0] for point in position_offsets}
        mounts = rot.normalise(rng.normal(size=(7, 4)))
        self.sensor_offsets = {
            point: {"position_offset": np.array(position_offsets[point]), "orientation_offset": m}
            for point, m in zip(BODY_POINTS, mounts, strict=True)
        }
        self.landmark_offsets = self.dims.landmark_offsets()
        self.offsets = self.dims.offsets()
        self.strain_open = rng.uniform(0.08, 0.3, size=STRAIN_CHANNEL_COUNT)
        self.strain_closed = rng.uniform(0.6, 0.92, size=STRAIN_CHANNEL_COUNT)
        sigma = 0.001 * noise
        self._pos_noise = rng.normal(scale=sigma, size=(_NOISE_TABLE_FRAMES, 7, 3))
        rot_noise = rng.normal(scale=np.radians(0.3) * noise, size=(_NOISE_TABLE_FRAMES, 7, 3))
        if neck_noise_deg > 0:
            direction = rot.unit(rng.normal(size=(_NOISE_TABLE_FRAMES, 3)))
            magnitude = rng.uniform(0, np.radians(neck_noise_deg), size=(_NOISE_TABLE_FRAMES, 1))
            rot_noise[:, 1] += direction * magnitude
        self._rot_noise = rot.from_rotation_vector(rot_noise)
        self._strain_noise = rng.normal(
            scale=0.004 * noise, size=(_NOISE_TABLE_FRAMES, STRAIN_CHANNEL_COUNT)
        )
        self._dropout = rng.uniform(size=(_NOISE_TABLE_FRAMES, POINT_COUNT)) < dropout
        self.knee_lean = self._lean_for_knees()

    # ----------------------------------------------------------------------------------
    # Public API

    def calibration(self) -> dict:
        """The performer profile from the simulated skeleton (exact, noise-free)."""
        return make_profile(
            name=f"sim {self.dims.height:.2f} m",
            source=self.source,
            dims=self.dims,
            sensor_offsets=self.sensor_offsets,
            landmark_offsets=self.landmark_offsets,
            offsets=self.offsets,
            strain_open=self.strain_open,
            strain_closed=self.strain_closed,
            strain_channels=STRAIN_CHANNELS,
        )

    def sample(self, times_s) -> SensorSamples:
        """Noisy sensor samples at ``times_s`` (N,) seconds (see the module docstring)."""
        times = as_times(times_s)
        state = self._solve(times)
        positions, quats = sensors_from_segments(
            state["origins"], state["orientations"], self.sensor_offsets
        )
        frame = np.round(times * self.rate_hz).astype(np.int64) % _NOISE_TABLE_FRAMES
        positions = positions + self._pos_noise[frame]
        quats = rot.positive_w(rot.multiply(self._rot_noise[frame], quats))
        valid = ~self._dropout[frame]
        positions = np.where(valid[..., None], positions, np.nan)
        quats = np.where(valid[..., None], quats, np.nan)
        curl = state["curl"]
        raw = self.strain_open + curl * (self.strain_closed - self.strain_open)
        strain = np.clip(raw + self._strain_noise[frame], 0.0, 1.0)
        return SensorSamples(times, positions, quats, valid, strain)

    def reference_pose_samples(self, count: int = 30) -> SensorSamples:
        """Noisy samples of the performer standing in the reference pose (for calibration)."""
        n = count
        zeros = np.zeros(n)
        identity = np.broadcast_to(rot.IDENTITY, (n, 4)).copy()
        origins = self._reference_origins(n)
        orientations = {seg: identity for seg in origins}
        positions, quats = sensors_from_segments(origins, orientations, self.sensor_offsets)
        frame = np.arange(n) % _NOISE_TABLE_FRAMES
        positions = positions + self._pos_noise[frame]
        quats = rot.positive_w(rot.multiply(self._rot_noise[frame], quats))
        strain = np.broadcast_to(self.strain_open, (n, STRAIN_CHANNEL_COUNT)).copy()
        return SensorSamples(zeros, positions, quats, np.ones((n, POINT_COUNT), bool), strain)

    def ground_truth(self, times_s) -> GroundTruth:
        """Exact landmarks, joints, contacts, finger curl and mouth opening at ``times_s``."""
        times = as_times(times_s)
        state = self._solve(times)
        landmarks = landmarks_from_segments(
            state["origins"], state["orientations"], self.landmark_offsets
        )
        joints = dict(state["joints"])
        joints["finger_curl"] = state["curl"][:, :8]
        joints["mouth_open"] = state["curl"][:, 8]
        return GroundTruth(times, landmarks, joints, state["contacts"])

    # ----------------------------------------------------------------------------------
    # The motion script

    def _timeline(self, local: np.ndarray):
        """Per frame: index of the current key, blend weight to the next, and hold flag."""
        starts = np.cumsum([0.0] + [k.hold + k.move for k in self.keys])[:-1]
        holds = np.array([k.hold for k in self.keys])
        moves = np.array([k.move for k in self.keys])
        index = np.clip(np.searchsorted(starts, local, side="right") - 1, 0, len(self.keys) - 1)
        into = local - starts[index]
        moving = into - holds[index]
        blend = np.where(moving > 0, _smoothstep(moving / np.maximum(moves[index], 1e-9)), 0.0)
        held = moving <= 0
        return index, blend, held

    def _feet(self, local: np.ndarray):
        """Ankle positions, foot yaws and planted flags for both feet (N, 2, ...)."""
        n = len(local)
        h = self.dims.height
        ankles = np.zeros((n, 2, 3))
        foot_yaw = np.zeros((n, 2))
        planted = np.ones((n, 2), bool)

        def stand(side_sign, forward, body_yaw, inward):
            local_pos = np.stack(
                (
                    side_sign * (self.dims.hip_half_spacing - inward),
                    -forward,
                    np.full_like(forward, self.dims.ankle_height),
                ),
                axis=-1,
            )
            return rot.rotate(_yaw(body_yaw), local_pos)

        for col, (side, sign) in enumerate((("L", 1.0), ("R", -1.0))):
            own = [s for s in self.steps if s.side == side]
            prev_t = 0.0
            # Planted where the body stood when the foot last landed.
            t_points = [prev_t] + [s.end for s in own]
            fwd_points = [0.0] + [s.forward for s in own]
            yaw_points = [0.0] + [self._yaw_at(s.end) for s in own]
            inward = np.array([0.0] + [s.inward for s in own]) * h
            position = stand(sign, np.array(fwd_points) * h, np.array(yaw_points), inward)
            seg = np.clip(np.searchsorted(np.array(t_points), local, side="right") - 1, 0, None)
            ankles[:, col] = position[seg]
            foot_yaw[:, col] = np.array(yaw_points)[seg]
            for i, s in enumerate(own):
                swing = (local >= s.start) & (local < s.end)
                if not np.any(swing):
                    continue
                u = _smoothstep((local[swing] - s.start) / (s.end - s.start))
                a, b = position[i], position[i + 1]
                ankles[swing, col] = a + (b - a) * u[:, None]
                ankles[swing, col, 2] += s.lift * h * np.sin(np.pi * u)
                ankles[swing, col, :2] += (
                    rot.rotate(_yaw(yaw_points[i + 1]), np.array([0.0, -0.3 * s.lift * h, 0.0]))[:2]
                    * np.sin(np.pi * u)[:, None]
                )
                foot_yaw[swing, col] = yaw_points[i] + (yaw_points[i + 1] - yaw_points[i]) * u
                planted[swing, col] = False
        return ankles, foot_yaw, planted

    def _centre_at(self, t):
        """Forward travel of the body centre (fraction of stature) at local time ``t``."""
        t = np.asarray(t, dtype=float)
        if self.motion != "step":
            return np.zeros_like(t)
        out = _smoothstep((t - 0.3) / 1.5) * self.travel
        return out - _smoothstep((t - 2.2) / 1.5) * self.travel

    def _yaw_at(self, t):
        """Body heading (radians) at local time ``t``: a full turn for ``turn``."""
        t = np.asarray(t, dtype=float)
        if self.motion != "turn":
            return np.zeros_like(t)
        return 2.0 * np.pi * _smoothstep((t - 0.2) / 7.6)

    # ----------------------------------------------------------------------------------
    # Solving the body

    def _reference_origins(self, n: int) -> dict[str, np.ndarray]:
        d = self.dims
        off = self.offsets
        waist = np.array([0.0, 0.0, d.waist_height])
        neck = waist + np.array([0.0, 0.0, d.trunk])
        out = {"pelvis": waist, "chest": neck, "head": neck + off["head"]}
        for side in ("L", "R"):
            shoulder = neck + off[f"shoulder.{side}"]
            hip = waist + off[f"hip.{side}"]
            out[f"hand.{side}"] = shoulder + np.array([0.0, 0.0, -(d.upper_arm + d.forearm)])
            out[f"thigh.{side}"] = hip
            out[f"shin.{side}"] = hip - np.array([0.0, 0.0, d.thigh])
            out[f"foot.{side}"] = hip - np.array([0.0, 0.0, d.thigh + d.shank])
        return {k: np.broadcast_to(v, (n, 3)).copy() for k, v in out.items()}

    def _trunk_and_legs(self, waist_xy, yaw, squat, lean, ankles, foot_yaw):
        d = self.dims
        n = len(yaw)
        leg = d.thigh + d.shank
        heading = _yaw(yaw)
        pelvis_q = rot.multiply(heading, _pitch(lean))
        chest_q = rot.multiply(heading, _pitch(lean * 1.25))
        head_q = rot.multiply(heading, _pitch(lean * 0.6))
        # Leaning forward pushes the hips back to keep the balance over the feet.
        back = rot.rotate(heading, np.stack((0 * yaw, 0.45 * d.trunk * np.sin(lean), 0 * yaw), -1))
        waist = np.concatenate((waist_xy, (d.waist_height - squat * leg)[:, None]), axis=-1)
        waist = waist + back
        lumbar = waist + rot.rotate(pelvis_q, np.array([0.0, 0.0, 0.45 * d.trunk]))
        neck = lumbar + rot.rotate(chest_q, np.array([0.0, 0.0, 0.55 * d.trunk]))
        neck_segment_q = rot.slerp(chest_q, head_q, 0.5)
        head = neck + rot.rotate(neck_segment_q, self.offsets["head"])
        origins = {"pelvis": waist, "chest": neck, "head": head}
        orientations = {"pelvis": pelvis_q, "chest": chest_q, "head": head_q}
        joints = {"waist": waist, "neck": neck, "head": head}
        for col, side in enumerate(("L", "R")):
            hip = waist + rot.rotate(pelvis_q, self.offsets[f"hip.{side}"])
            foot_q = _yaw(foot_yaw[:, col])
            forward = rot.rotate(foot_q, np.array([0.0, -1.0, 0.0]))
            knee, ankle = two_bone_positions(hip, ankles[:, col], d.thigh, d.shank, forward)
            origins[f"thigh.{side}"] = hip
            orientations[f"thigh.{side}"] = bone_rotation(knee - hip, forward)
            origins[f"shin.{side}"] = knee
            orientations[f"shin.{side}"] = bone_rotation(ankle - knee, forward)
            origins[f"foot.{side}"] = ankle
            orientations[f"foot.{side}"] = foot_q
            joints[f"hip.{side}"] = hip
            joints[f"knee.{side}"] = knee
            joints[f"ankle.{side}"] = ankle
        del n
        return origins, orientations, joints

    def _hand_pose(self, name: str, side: str, origins, orientations):
        """World palm target (N, 3) and hand orientation (N, 4) of one key pose."""
        d = self.dims
        h = d.height
        sign = 1.0 if side == "L" else -1.0
        mirror = np.array([sign, 1.0, 1.0])
        chest_q = orientations["chest"]
        neck = origins["chest"]
        shoulder_local = self.offsets[f"shoulder.{side}"]
        arm = d.upper_arm + d.forearm

        def chest_dir(v):
            return rot.rotate(chest_q, np.asarray(v, dtype=float) * mirror)

        def from_wrist(wrist_local, fingers, palm_normal):
            q = _hand_orientation(chest_dir(fingers), chest_dir(palm_normal), side)
            wrist = neck + rot.rotate(chest_q, wrist_local)
            palm = wrist + rot.rotate(q, self.offsets[f"palm.{side}"])
            return palm, q

        def at_landmark(landmark, fingers, palm_normal):
            seg, offset = self.landmark_offsets[landmark]
            palm = origins[seg] + rot.rotate(orientations[seg], offset)
            q = _hand_orientation(chest_dir(fingers), chest_dir(palm_normal), side)
            return palm, q

        def limb(direction, reach=0.97):
            return shoulder_local + reach * arm * rot.unit(np.asarray(direction) * mirror)

        if name == "rest":
            return from_wrist(limb([0.06, 0.0, -1.0]), [0, 0, -1], [-1, 0, 0])
        if name == "hang":  # the reference pose: straight down, palm to the thigh
            return from_wrist(limb([0.0, 0.0, -1.0], 1.0), [0, 0, -1], [-1, 0, 0])
        if name == "spread_straight":
            return from_wrist(limb([1.0, 0.0, 0.0], 1.0), [1, 0, 0], [0, 0, -1])
        if name == "shoulder":
            return at_landmark(f"LM-shoulder.{side}", [0, 1, 0], [0, 0, -1])
        if name == "opposite_shoulder":
            other = "R" if side == "L" else "L"
            return at_landmark(f"LM-shoulder.{other}", [-0.5, 0.866, 0], [0, 0, -1])
        if name == "swing_fwd":
            return from_wrist(limb([0.06, -0.42, -0.9]), [0, -0.4, -0.9], [-1, 0, 0])
        if name == "swing_back":
            return from_wrist(limb([0.06, 0.36, -0.93]), [0, 0.35, -0.93], [-1, 0, 0])
        if name == "front":
            wrist = np.array([sign * 0.08 * h, -0.2 * h, -0.17 * h])
            return from_wrist(wrist, [0, -1, 0], [-1, 0, 0])
        if name == "spread":
            return from_wrist(limb([1.0, 0.0, 0.0], 0.98), [1, 0, 0], [0, 0, -1])
        if name == "overhead":
            return from_wrist(limb([0.12, 0.0, 1.0]), [0, 0, 1], [-1, 0, 0])
        if name == "clap":
            palm_local = np.array([0.0, -0.17 * h, -0.19 * h])
            q = _hand_orientation(chest_dir([0, -0.7, 0.7]), chest_dir([-1, 0, 0]), side)
            return neck + rot.rotate(chest_q, palm_local), q
        if name == "face":
            return at_landmark("LM-face", [0.25, 0, 1], [0, 1, 0])
        if name == "head_top":
            return at_landmark("LM-head_top", [-1, -0.2, 0], [0, 0, -1])
        if name == "knee":
            return at_landmark(f"LM-knee.{side}", [0, -0.7, -0.7], [0, 0.7, -0.7])
        if name == "hip":
            return at_landmark(f"LM-hip.{side}", [0, -0.5, -0.85], [-1, 0, 0])
        raise ValueError(f"unknown key pose {name!r}")

    def _lean_for_knees(self) -> float:
        """The forward lean (radians) at which this body's palms reach its knees."""
        if "knee" not in {k.left for k in self.keys}:
            return 0.0
        key = next(k for k in self.keys if k.left == "knee")
        leans = np.linspace(0.2, 1.4, 61)
        n = len(leans)
        ankles = np.zeros((n, 2, 3))
        ankles[:, 0] = [self.dims.hip_half_spacing, 0.0, self.dims.ankle_height]
        ankles[:, 1] = [-self.dims.hip_half_spacing, 0.0, self.dims.ankle_height]
        origins, orientations, _ = self._trunk_and_legs(
            np.zeros((n, 2)), np.zeros(n), np.full(n, key.squat), leans, ankles, np.zeros((n, 2))
        )
        palm, q = self._hand_pose("knee", "L", origins, orientations)
        wrist = palm - rot.rotate(q, self.offsets["palm.L"])
        shoulder = origins["chest"] + rot.rotate(orientations["chest"], self.offsets["shoulder.L"])
        reach = np.linalg.norm(wrist - shoulder, axis=-1)
        ok = reach < 0.93 * (self.dims.upper_arm + self.dims.forearm)
        needed = float(leans[np.argmax(ok)] if np.any(ok) else leans[-1])
        # Everyone bends at least this far, so that performers of different sizes do the
        # same motion (what the cross-performer comparison needs), not each their minimum.
        return max(needed, 1.0)

    def _solve(self, times: np.ndarray) -> dict:
        d = self.dims
        n = len(times)
        speed = 1.0 if self.speed is None else self.speed
        local = np.mod(times * speed, self.period_s)
        index, blend, held = self._timeline(local)
        nxt = (index + 1) % len(self.keys)
        keys = self.keys

        def param(name):
            values = np.array([getattr(k, name) for k in keys])
            if name == "lean":
                values = np.where(values < 0, self.knee_lean, values)
            return values[index] + (values[nxt] - values[index]) * blend

        squat = param("squat")
        lean = param("lean")
        forward = self._centre_at(local) * d.height
        yaw = self._yaw_at(local)
        ankles, foot_yaw, planted = self._feet(local)
        # The waist follows the body centre, not a lifted foot's swing.
        waist_xy = rot.rotate(_yaw(yaw), np.stack((0 * yaw, -forward, 0 * yaw), -1))[:, :2]
        origins, orientations, joints = self._trunk_and_legs(
            waist_xy, yaw, squat, lean, ankles, foot_yaw
        )
        contacts = {}
        pose_names = {"L": [k.left for k in keys], "R": [k.right for k in keys]}
        for side, sign in (("L", 1.0), ("R", -1.0)):
            names = pose_names[side]
            poses = sorted(set(names))
            solved = [self._hand_pose(pose, side, origins, orientations) for pose in poses]
            all_palms = np.stack([p for p, _ in solved])
            all_quats = np.stack([q for _, q in solved])
            pose_of_key = np.array([poses.index(name) for name in names])
            frames = np.arange(n)
            cur_palm = all_palms[pose_of_key[index], frames]
            cur_q = all_quats[pose_of_key[index], frames]
            nxt_palm = all_palms[pose_of_key[nxt], frames]
            nxt_q = all_quats[pose_of_key[nxt], frames]
            palm = cur_palm + (nxt_palm - cur_palm) * blend[:, None]
            # Hands travel in front of the body, not through the shoulder: an arc forward
            # and out while moving between two different key poses.
            moving = np.array([names[i] != names[j] for i, j in zip(index, nxt, strict=True)])
            arc = np.sin(np.pi * blend) * moving
            outward = rot.rotate(
                orientations["chest"], np.array([sign * 0.05, -0.14, 0.0]) * d.height
            )
            palm = palm + outward * arc[:, None]
            hand_q = rot.slerp(cur_q, nxt_q, blend)
            wrist_target = palm - rot.rotate(hand_q, self.offsets[f"palm.{side}"])
            shoulder = origins["chest"] + rot.rotate(
                orientations["chest"], self.offsets[f"shoulder.{side}"]
            )
            # The performer's own elbows hang back, down and a little out.
            pole = rot.rotate(orientations["chest"], np.array([sign * 0.35, 0.6, -0.7]))
            elbow, wrist = two_bone_positions(shoulder, wrist_target, d.upper_arm, d.forearm, pole)
            origins[f"hand.{side}"] = wrist
            orientations[f"hand.{side}"] = hand_q
            joints[f"shoulder.{side}"] = shoulder
            joints[f"elbow.{side}"] = elbow
            joints[f"wrist.{side}"] = wrist
            for pose, landmark in _CONTACT_POSES.items():
                at = np.array([p == pose for p in names])[index] & held
                if not np.any(at) and pose not in names:
                    continue
                other = "LM-palm.R" if side == "L" else "LM-palm.L"
                target = (
                    other
                    if landmark is None
                    else landmark.format(side=side, other="R" if side == "L" else "L")
                )
                name = f"LM-palm.{side}~{target}"
                contacts[name] = contacts.get(name, np.zeros(n, bool)) | at
        contacts.pop("LM-palm.R~LM-palm.L", None)
        contacts["foot.L~floor"] = planted[:, 0]
        contacts["foot.R~floor"] = planted[:, 1]
        # Finger curl and mouth: slow independent waves, so every channel moves, unless
        # the keys set it (the calibration's fists and open hands).
        if any(k.curl is not None for k in keys):
            level = np.array([0.5 if k.curl is None else k.curl for k in keys])
            value = level[index] + (level[nxt] - level[index]) * blend
            curl = np.repeat(value[:, None], STRAIN_CHANNEL_COUNT, axis=1)
        else:
            phase = np.arange(STRAIN_CHANNEL_COUNT) * 0.7
            curl = 0.5 + 0.45 * np.sin(2 * np.pi * times[:, None] / 3.1 + phase)
        return {
            "origins": origins,
            "orientations": orientations,
            "joints": joints,
            "contacts": contacts,
            "curl": curl,
        }


SIM_FLOATS = ("height", "arm", "leg", "shoulders", "noise", "neck_noise_deg", "dropout")
SIM_INTEGERS = ("seed", "loops")


def open_sim(url: DeviceUrl) -> SimPerformer:
    """The performer of a parsed ``sim://MOTION?...`` URL (see :data:`URL_FORM`)."""
    kwargs: dict = {}
    for key in url.params:
        if key in SIM_FLOATS:
            kwargs[key] = url.number(key, 0.0, URL_FORM)
        elif key in SIM_INTEGERS:
            kwargs[key] = url.integer(key, 0, URL_FORM)
        elif key == "mount":
            kwargs["mount"] = url.get("mount")
        elif key == "speed":
            kwargs["speed"] = url.number_or("speed", "max", URL_FORM)
        else:
            raise UrlError(f"{url.text}: unknown sim parameter {key!r} ({URL_FORM})")
    return SimPerformer(url.target.strip("/"), source=url.text, **kwargs)
