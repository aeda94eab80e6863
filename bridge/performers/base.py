"""What every performer gives: seven attention-point sensors, strain channels, a profile.

A performer is a source of sensor samples at any time: a simulated human (``sim://``) or
a motion-capture file played through virtual sensors (``bvh://``). Both give the same
:class:`SensorSamples` a real tracker gives after the bridge has placed it in the studio:

- positions in metres, studio frame, Blender axes (right-handed, Z up, the floor at
  Z = 0, the performer initially facing -Y so that their left is +X);
- orientations as unit quaternions (w, x, y, z) rotating sensor-frame vectors into the
  studio frame;
- a valid flag per sensor, and raw strain-gauge channels in [0, 1].

Performer profile (``Performer.calibration()``), a JSON-compatible dict; the add-on's
``addon/core/profile.py`` parses and validates it. Schema ``lucy-live.performer-profile``
version 1. All lengths in metres. "Reference pose" means standing upright facing -Y,
arms hanging straight down with the palms towards the thighs, legs straight: every body
segment's orientation is then the identity, so offsets below are plain studio axes.

``{"format": "lucy-live.performer-profile", "version": 1, "name": str, "source": str,
"height": m, "segments": {"upper_arm", "forearm", "thigh", "shank", "ankle_height",
"foot_length": m}, "offsets": {"shoulder.L"/"shoulder.R": shoulder joint from the neck
base, "hip.L"/"hip.R": hip joint from the waist point, "palm.L"/"palm.R": palm centre from
the wrist, "head": head point (skull base) from the neck base, "heel.L/R", "toe.L/R":
heel and toe tip from the ankle: [x, y, z]}, "reference": {"waist_height",
"neck_base_height": m}, "sensors": {body point: {"position_offset": [x, y, z] sensor from
its point in the segment frame, "orientation_offset": [w, x, y, z] sensor frame to segment
frame}}, "landmarks": {"LM-face", ...: {"segment": one of SEGMENTS, "offset": [x, y, z]
from the segment origin}}, "strain": {"channels": [9 names], "open": [9], "closed": [9]}}``

Segment origins: pelvis = waist point (between the hip joints), chest = neck base (C7),
head = head point (top of the neck), hand = wrist, thigh = hip joint, shin = knee, foot =
ankle.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ...common.body import SensorSamples


@dataclass(frozen=True)
class GroundTruth:
    """What the performer really did, for metrics (never given to the retargeter).

    ``landmarks``: name -> (N, 3) positions in metres, studio frame, of the performer's own
    landmarks (same names as the character's: LM-face, LM-palm.L, ...). ``joints``: name
    -> (N, 3) joint centres (shoulder.L, elbow.L, wrist.L, hip.L, knee.L, ankle.L, waist,
    neck, head, ...). ``contacts``: name -> (N,) bool, e.g. ``"LM-palm.L~LM-palm.R"``
    (hands touching each other) or ``"LM-palm.L~LM-face"``, and ``"foot.L~floor"``
    (foot planted).
    """

    times_s: np.ndarray
    landmarks: dict[str, np.ndarray]
    joints: dict[str, np.ndarray]
    contacts: dict[str, np.ndarray] = field(default_factory=dict)


class Performer(ABC):
    """A source of sensor samples; see the module docstring for the profile schema."""

    rate_hz: float
    duration_s: float | None
    realtime: bool

    @abstractmethod
    def sample(self, times_s: np.ndarray) -> SensorSamples:
        """Sensor samples at ``times_s`` (N,) seconds from the start."""

    @abstractmethod
    def calibration(self) -> dict:
        """The performer profile (JSON-compatible dict, schema in the module docstring)."""

    @abstractmethod
    def ground_truth(self, times_s: np.ndarray) -> GroundTruth:
        """The performer's own landmarks, joints and contacts at ``times_s`` (N,)."""

    def frame_times(self, duration_s: float | None = None) -> np.ndarray:
        """Sample times at the native rate over ``duration_s`` (default: the whole take)."""
        length = self.duration_s if duration_s is None else duration_s
        if length is None:
            raise ValueError("an endless performer needs an explicit duration_s")
        count = int(np.floor(length * self.rate_hz + 1e-9))
        return np.arange(count, dtype=float) / self.rate_hz


def as_times(times_s) -> np.ndarray:
    """Validate sample times: a 1-D array of finite seconds."""
    times = np.asarray(times_s, dtype=float)
    if times.ndim == 0:
        times = times[None]
    if times.ndim != 1:
        raise ValueError(f"times_s must be a 1-D array of seconds, got shape {times.shape}")
    if not np.all(np.isfinite(times)):
        raise ValueError("times_s must be finite seconds")
    return times


def vec(v) -> list[float]:
    """A JSON-friendly list of floats."""
    return [float(x) for x in np.asarray(v, dtype=float).ravel()]
