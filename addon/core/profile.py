"""Performer profiles: body dimensions, sensor mounting and landmarks, as JSON.

The schema (``lucy-live.performer-profile`` version 1) is produced by the bridge's
performers (``bridge/performers/base.py`` documents it) and by the calibration functions
here; this module parses and validates it. All lengths are metres. The reference pose is
standing upright facing -Y, arms hanging straight down with the palms to the thighs, legs
straight: every segment's orientation is the identity then, so offsets are studio axes.

Calibration from a reference pose finds each sensor's orientation offset (sensor frame
to segment frame): ``segment = sensor * conj(offset)``. Landmark touches move a landmark
to where the palm was when the performer touched it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat

# The profile schema (format, segments, strain channels) is defined once, by the bridge
# that writes profiles (bridge/performers/base.py, numpy only); this module reads it.
from ...common.body import (
    BODY_POINTS,
    PROFILE_FORMAT,
    PROFILE_VERSION,
    SEGMENTS,
    STRAIN_CHANNELS,
    SensorSamples,
)
from ...common.files import FileReadError, read_json_file
from ...common.plausibility import profile_size_problem

_SEGMENT_LENGTHS: Final = ("upper_arm", "forearm", "thigh", "shank", "ankle_height", "foot_length")
_OFFSETS: Final = (
    *(f"{name}.{side}" for name in ("shoulder", "hip", "palm", "heel", "toe") for side in "LR"),
    "head",
)


class ProfileError(ValueError):
    """An invalid performer profile; the message names the field and what was expected."""


def _vector(value, where: str, size: int = 3) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProfileError(f"{where}: expected {size} numbers, got {value!r}") from None
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ProfileError(f"{where}: expected {size} finite numbers, got {value!r}")
    return array


def _positive(value, where: str) -> float:
    if not isinstance(value, int | float) or not np.isfinite(value) or value <= 0:
        raise ProfileError(f"{where}: expected a positive length in metres, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class PerformerProfile:
    """A parsed performer profile (metres; quaternions (w, x, y, z))."""

    name: str
    height: float
    segments: dict[str, float]
    offsets: dict[str, np.ndarray]
    waist_height: float
    neck_base_height: float
    sensor_positions: np.ndarray  # (7, 3) sensor from its point, segment frame
    sensor_orientations: np.ndarray  # (7, 4) sensor frame -> segment frame
    landmarks: dict[str, tuple[str, np.ndarray]]  # name -> (segment, offset)
    strain_open: np.ndarray
    strain_closed: np.ndarray
    strain_channels: tuple[str, ...] = STRAIN_CHANNELS
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def arm_length(self) -> float:
        return self.segments["upper_arm"] + self.segments["forearm"]

    @property
    def leg_length(self) -> float:
        return self.segments["thigh"] + self.segments["shank"]

    # ----------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict) -> PerformerProfile:
        """Parse and validate a profile dict; :class:`ProfileError` names the bad field.
        The height and segment lengths must be a performer's
        (:func:`~lucy_live.common.plausibility.profile_size_problem`)."""
        if not isinstance(data, dict):
            raise ProfileError(
                f"performer profile must be a JSON object, got {type(data).__name__}"
            )
        if data.get("format") != PROFILE_FORMAT:
            raise ProfileError(
                f"profile.format: expected {PROFILE_FORMAT!r}, got {data.get('format')!r}"
            )
        if data.get("version") != PROFILE_VERSION:
            raise ProfileError(
                f"profile.version: expected {PROFILE_VERSION}, got {data.get('version')!r}"
            )
        height = _positive(data.get("height"), "profile.height")
        raw_segments = data.get("segments")
        if not isinstance(raw_segments, dict):
            raise ProfileError("profile.segments: expected an object of lengths in metres")
        segments = {}
        for key in _SEGMENT_LENGTHS:
            if key not in raw_segments:
                raise ProfileError(f"profile.segments.{key}: missing (metres)")
            segments[key] = _positive(raw_segments[key], f"profile.segments.{key}")
        # The performer limits every profile is held to (lucy calibrate's stature range,
        # each segment's share of it): a profile from a file, a take or the bridge alike.
        problem = profile_size_problem(height, segments)
        if problem is not None:
            raise ProfileError(problem)
        raw_offsets = data.get("offsets") or {}
        offsets = {}
        for key in _OFFSETS:
            if key not in raw_offsets:
                raise ProfileError(f"profile.offsets.{key}: missing ([x, y, z] metres)")
            offsets[key] = _vector(raw_offsets[key], f"profile.offsets.{key}")
        reference = data.get("reference") or {}
        waist = _positive(reference.get("waist_height"), "profile.reference.waist_height")
        neck = _positive(reference.get("neck_base_height"), "profile.reference.neck_base_height")
        sensors = data.get("sensors")
        if not isinstance(sensors, dict):
            raise ProfileError("profile.sensors: expected an object keyed by body point")
        positions = np.zeros((7, 3))
        orientations = np.zeros((7, 4))
        for i, point in enumerate(BODY_POINTS):
            entry = sensors.get(point)
            if not isinstance(entry, dict):
                raise ProfileError(f"profile.sensors.{point}: missing")
            positions[i] = _vector(
                entry.get("position_offset"), f"profile.sensors.{point}.position_offset"
            )
            q = _vector(
                entry.get("orientation_offset"), f"profile.sensors.{point}.orientation_offset", 4
            )
            if abs(np.linalg.norm(q) - 1.0) > 1e-3:
                raise ProfileError(
                    f"profile.sensors.{point}.orientation_offset: expected a unit quaternion "
                    f"(w, x, y, z), got norm {np.linalg.norm(q):.4f}"
                )
            orientations[i] = q / np.linalg.norm(q)
        landmarks = {}
        for name, entry in (data.get("landmarks") or {}).items():
            if not isinstance(entry, dict) or entry.get("segment") not in SEGMENTS:
                raise ProfileError(
                    f"profile.landmarks.{name}.segment: expected one of {', '.join(SEGMENTS)}, "
                    f"got {entry.get('segment') if isinstance(entry, dict) else entry!r}"
                )
            landmarks[name] = (
                entry["segment"],
                _vector(entry.get("offset"), f"profile.landmarks.{name}.offset"),
            )
        strain = data.get("strain") or {}
        channels = tuple(strain.get("channels", STRAIN_CHANNELS))
        count = len(channels)
        s_open = _vector(strain.get("open", [0.0] * count), "profile.strain.open", count)
        s_closed = _vector(strain.get("closed", [1.0] * count), "profile.strain.closed", count)
        if np.any(np.abs(s_closed - s_open) < 1e-6):
            raise ProfileError("profile.strain: open and closed values must differ per channel")
        known = {"format", "version", "name", "source", "height", "segments", "offsets"}
        known |= {"reference", "sensors", "landmarks", "strain"}
        return cls(
            name=str(data.get("name", "")),
            height=height,
            segments=segments,
            offsets=offsets,
            waist_height=waist,
            neck_base_height=neck,
            sensor_positions=positions,
            sensor_orientations=orientations,
            landmarks=landmarks,
            strain_open=s_open,
            strain_closed=s_closed,
            strain_channels=channels,
            source=str(data.get("source", "")),
            extra={k: v for k, v in data.items() if k not in known},
        )

    def to_dict(self) -> dict:
        """The JSON-compatible dict (round-trips through :meth:`from_dict`)."""

        def v(a):
            return [float(x) for x in np.asarray(a).ravel()]

        out = {
            "format": PROFILE_FORMAT,
            "version": PROFILE_VERSION,
            "name": self.name,
            "source": self.source,
            "height": self.height,
            "segments": dict(self.segments),
            "offsets": {k: v(a) for k, a in self.offsets.items()},
            "reference": {
                "waist_height": self.waist_height,
                "neck_base_height": self.neck_base_height,
            },
            "sensors": {
                point: {
                    "position_offset": v(self.sensor_positions[i]),
                    "orientation_offset": v(self.sensor_orientations[i]),
                }
                for i, point in enumerate(BODY_POINTS)
            },
            "landmarks": {
                name: {"segment": seg, "offset": v(off)}
                for name, (seg, off) in self.landmarks.items()
            },
            "strain": {
                "channels": list(self.strain_channels),
                "open": v(self.strain_open),
                "closed": v(self.strain_closed),
            },
        }
        out.update(self.extra)
        return out

    def save(self, path: str | Path) -> None:
        """Write the profile as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> PerformerProfile:
        """Read a JSON profile; errors name the file."""
        try:
            data = read_json_file(path, "performer profile")
        except FileReadError as err:
            raise ProfileError(str(err)) from None
        try:
            return cls.from_dict(data)
        except ProfileError as err:
            raise ProfileError(f"{path}: {err}") from None

    # ----------------------------------------------------------------------------------

    def segment_orientations(self, sensor_orientations: np.ndarray) -> np.ndarray:
        """Segment orientations (N, 7, 4) relative to the reference pose from sensor
        orientations (N, 7, 4): ``segment = sensor * conj(mount)``; (w, x, y, z)."""
        return quat.multiply(sensor_orientations, quat.conjugate(self.sensor_orientations))

    def attention_points(
        self, sensor_positions: np.ndarray, segment_orientations: np.ndarray
    ) -> np.ndarray:
        """The attention points (N, 7, 3) metres: sensor positions minus their offsets."""
        return sensor_positions - quat.rotate(segment_orientations, self.sensor_positions)

    def reference_points(self) -> np.ndarray:
        """Attention points (7, 3) in the reference pose, standing at the origin."""
        waist = np.array([0.0, 0.0, self.waist_height])
        neck = np.array([0.0, 0.0, self.neck_base_height])
        head = neck + self.offsets["head"]
        out = [waist, neck, head]
        for side in "LR":
            out.append(neck + self.offsets[f"shoulder.{side}"] - [0, 0, self.arm_length])
        for side in "LR":
            hip = waist + self.offsets[f"hip.{side}"]
            out.append(hip - [0, 0, self.leg_length])
        return np.array(out)

    def reference_sensor_positions(self) -> np.ndarray:
        """Sensor positions (7, 3) metres of the performer standing in the reference pose
        at the origin (every segment at its reference orientation)."""
        return self.reference_points() + self.sensor_positions


def calibrate_reference_pose(profile: PerformerProfile, frames: SensorSamples) -> PerformerProfile:
    """Sensor orientation offsets from frames of the performer standing in the reference
    pose (a second or so; averaged). Returns a new profile; positions offsets are kept."""
    valid = frames.valid & np.all(np.isfinite(frames.orientations), axis=-1)
    mounts = np.zeros((7, 4))
    for i, point in enumerate(BODY_POINTS):
        q = frames.orientations[valid[:, i], i]
        if len(q) == 0:
            raise ProfileError(f"calibration: no valid reading of the {point} sensor")
        # Average quaternions on one hemisphere (small spread around the mean).
        q = np.where(np.sum(q * q[0], axis=-1, keepdims=True) < 0, -q, q)
        mounts[i] = quat.normalise(q.mean(axis=0))
    return replace(profile, sensor_orientations=mounts)


def refine_landmark(
    profile: PerformerProfile,
    landmark: str,
    side: str,
    frames: SensorSamples,
    segment_pose: tuple[np.ndarray, np.ndarray],
) -> PerformerProfile:
    """Move ``landmark`` to where the ``side`` palm was while touching it.

    ``frames``: the touch (a few frames, averaged); ``segment_pose``: (origins (N, 3),
    orientations (N, 4)) of the landmark's segment at those frames, e.g. from
    :func:`performer_segments`. Returns a new profile.
    """
    if landmark not in profile.landmarks:
        raise ProfileError(f"landmark touch: unknown landmark {landmark!r}")
    if side not in ("L", "R"):
        raise ProfileError(f"landmark touch: side must be 'L' or 'R', got {side!r}")
    segment = profile.landmarks[landmark][0]
    seg_q = profile.segment_orientations(frames.orientations)
    points = profile.attention_points(frames.positions, seg_q)
    hand = 3 if side == "L" else 4
    palm = points[:, hand] + quat.rotate(seg_q[:, hand], profile.offsets[f"palm.{side}"])
    origin, orientation = segment_pose
    local = quat.rotate_inverse(orientation, palm - origin)
    landmarks = dict(profile.landmarks)
    landmarks[landmark] = (segment, local.mean(axis=0))
    return replace(profile, landmarks=landmarks)
