"""The body vocabulary both halves of Lucy Live speak: attention points, segments,
strain channels, landmarks, the performer-profile format, and the sensor-samples type.

It sits below the bridge and the add-on (numpy only, no sibling import): the bridge's
performers, devices, assembler and wire format and the add-on's retargeting core take
every name, order and count from here, so they cannot drift apart.

Frames and units of :class:`SensorSamples`: positions in metres in the studio frame with
Blender axes (right-handed, Z up, floor Z = 0, the performer initially facing -Y);
orientations unit quaternions (w, x, y, z) rotating sensor-frame vectors into the studio
frame; strain raw gauge values in [0, 1]; times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

BODY_POINTS: Final = ("waist", "neck", "head", "hand.L", "hand.R", "foot.L", "foot.R")
"""The seven attention points, in sensor order."""

SEGMENT_OF_POINT: Final = {
    "waist": "pelvis",
    "neck": "chest",
    "head": "head",
    "hand.L": "hand.L",
    "hand.R": "hand.R",
    "foot.L": "foot.L",
    "foot.R": "foot.R",
}

SEGMENTS: Final = (
    "pelvis",
    "chest",
    "head",
    "hand.L",
    "hand.R",
    "thigh.L",
    "thigh.R",
    "shin.L",
    "shin.R",
    "foot.L",
    "foot.R",
)

STRAIN_CHANNELS: Final = (
    "thumb.L",
    "index.L",
    "middle.L",
    "ring_pinky.L",
    "thumb.R",
    "index.R",
    "middle.R",
    "ring_pinky.R",
    "mouth",
)
"""The seed's nine strain-gauge channels: four per hand, then the mouth."""

LANDMARKS: Final = (
    "LM-head_top",
    "LM-face",
    "LM-chin",
    "LM-chest",
    "LM-shoulder.L",
    "LM-shoulder.R",
    "LM-hip.L",
    "LM-hip.R",
    "LM-knee.L",
    "LM-knee.R",
    "LM-palm.L",
    "LM-palm.R",
    "LM-sole.L",
    "LM-sole.R",
)

PERFORMER_HEIGHT_RANGE_M: Final = (1.0, 2.3)
"""Statures a performer may have (metres); outside it the units are almost surely wrong."""


def anatomical_landmarks(
    height: float,
    *,
    head_top: np.ndarray,
    shoulders: dict[str, np.ndarray],
    hips: dict[str, np.ndarray],
    palms: dict[str, np.ndarray],
    thigh: float,
    ankle_height: float,
    foot_length: float,
) -> dict[str, tuple[str, np.ndarray]]:
    """A performer's landmarks by anatomy, name -> (segment, offset from the segment
    origin in the reference pose), metres.

    The one rule every performer without touches (simulated, BVH, VMC) and the
    calibration's defaults share, with the character's definitions: ``head_top`` from the
    head point; ``shoulders``/``hips`` side -> the joint from the neck base / the waist
    point (so a hip landmark sits on the hip joint, not on the root); ``palms`` side ->
    palm centre from the wrist; ``thigh``, ``ankle_height``, ``foot_length`` metres.
    """
    h = float(height)
    lm = {
        "LM-head_top": ("head", np.asarray(head_top, dtype=float)),
        "LM-face": ("head", np.array([0.0, -0.058 * h, 0.035 * h])),
        "LM-chin": ("head", np.array([0.0, -0.05 * h, -0.018 * h])),
        "LM-chest": ("chest", np.array([0.0, -0.06 * h, -0.06 * h])),
    }
    for side, sign in (("L", 1.0), ("R", -1.0)):
        lm[f"LM-shoulder.{side}"] = (
            "chest",
            np.asarray(shoulders[side], dtype=float) + np.array([0.0, -0.005 * h, 0.025 * h]),
        )
        lm[f"LM-hip.{side}"] = (
            "pelvis",
            np.asarray(hips[side], dtype=float) + np.array([sign * 0.045 * h, 0.0, 0.055 * h]),
        )
        lm[f"LM-knee.{side}"] = (f"thigh.{side}", np.array([0.0, -0.028 * h, -thigh + 0.006 * h]))
        lm[f"LM-palm.{side}"] = (f"hand.{side}", np.asarray(palms[side], dtype=float))
        lm[f"LM-sole.{side}"] = (
            f"foot.{side}",
            np.array([0.0, -0.2 * foot_length, -ankle_height]),
        )
    return lm


PROFILE_FORMAT: Final = "lucy-live.performer-profile"
PROFILE_VERSION: Final = 1

POINT_COUNT: Final = len(BODY_POINTS)
STRAIN_CHANNEL_COUNT: Final = len(STRAIN_CHANNELS)
WAIST, NECK, HEAD, HAND_L, HAND_R, FOOT_L, FOOT_R = range(POINT_COUNT)
"""Indices of the attention points in :data:`BODY_POINTS` (sensor order)."""


@dataclass(frozen=True)
class SensorSamples:
    """Sensor readings at N sample times (see the module docstring for frames and units).

    ``times_s`` (N,) seconds; ``positions`` (N, 7, 3) metres; ``orientations`` (N, 7, 4)
    quaternions (w, x, y, z), sensor frame to studio frame; ``valid`` (N, 7) bool;
    ``strain`` (N, C) raw values in [0, 1] (C = :data:`STRAIN_CHANNEL_COUNT` from every
    device; a profile may calibrate fewer). Sensor order is :data:`BODY_POINTS`, strain
    order :data:`STRAIN_CHANNELS`. Invalid readings may hold anything (NaN included).
    Fields are converted to float (bool for ``valid``) arrays; a wrong shape raises
    ``ValueError`` naming the field and the expected shape.
    """

    times_s: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    strain: np.ndarray

    def __post_init__(self) -> None:
        fields = {
            "times_s": np.asarray(self.times_s, dtype=float),
            "positions": np.asarray(self.positions, dtype=float),
            "orientations": np.asarray(self.orientations, dtype=float),
            "valid": np.asarray(self.valid, dtype=bool),
            "strain": np.asarray(self.strain, dtype=float),
        }
        n = len(fields["times_s"]) if fields["times_s"].ndim == 1 else -1
        expected = {
            "times_s": ((n,), "seconds"),
            "positions": ((n, POINT_COUNT, 3), "metres"),
            "orientations": ((n, POINT_COUNT, 4), "quaternions (w, x, y, z)"),
            "valid": ((n, POINT_COUNT), "bool"),
        }
        for name, (shape, what) in expected.items():
            if fields[name].shape != shape:
                raise ValueError(
                    f"SensorSamples.{name} must be {_shape(shape)} {what}, got {fields[name].shape}"
                )
        strain = fields["strain"]
        if strain.ndim != 2 or strain.shape[0] != n:
            raise ValueError(
                f"SensorSamples.strain must be (N={n}, channels) in [0, 1], got {strain.shape}"
            )
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    @classmethod
    def coerce(cls, samples) -> SensorSamples:
        """``samples`` itself if it is one, else a copy of any object with the same fields
        (``times_s`` may be missing: frame numbers are used)."""
        if isinstance(samples, cls):
            return samples
        fields = {
            name: getattr(samples, name, None)
            for name in ("positions", "orientations", "valid", "strain")
        }
        times = getattr(samples, "times_s", None)
        if times is None:
            times = np.arange(len(np.atleast_1d(fields["positions"])), dtype=float)
        return cls(times, **fields)

    def __len__(self) -> int:
        return len(self.times_s)


def _shape(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join("N" if i == 0 else str(d) for i, d in enumerate(shape)) + ")"
