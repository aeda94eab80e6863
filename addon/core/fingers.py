"""Fingers and mouth from the strain-gauge channels.

Each raw channel is calibrated per performer by its open and closed values: ``curl =
(raw - open) / (closed - open)``, clipped to [0, 1]. A :class:`StrainMap` says which bones
a channel bends and by how much at full curl (radians about each bone's local X axis,
the axis Blender fingers and jaws hinge about). The default is the seed's nine channels:
per hand thumb, index, middle, ring+pinky, then the mouth (jaw).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np

from ...common.body import STRAIN_CHANNELS

# Full-curl angles (radians) of the three joints of a finger and of the thumb.
FINGER_CURL: Final = (1.25, 1.5, 1.0)
THUMB_CURL: Final = (0.5, 0.7, 0.9)
JAW_OPEN: Final = 0.35


@dataclass(frozen=True)
class StrainMap:
    """channel index -> [(bone role, radians at full curl)], plus channel names."""

    channels: tuple[str, ...] = STRAIN_CHANNELS
    bends: dict[int, tuple[tuple[str, float], ...]] = field(default_factory=dict)

    @classmethod
    def seed_default(cls) -> StrainMap:
        """The seed's nine channels on Lucy's bone roles."""
        bends: dict[int, tuple[tuple[str, float], ...]] = {}
        for s, side in enumerate("LR"):
            base = 4 * s

            def finger(name, angles, side=side):
                return tuple((f"{name}.{i:02d}.{side}", a) for i, a in enumerate(angles, 1))

            bends[base + 0] = finger("thumb", THUMB_CURL)
            bends[base + 1] = finger("f_index", FINGER_CURL)
            bends[base + 2] = finger("f_middle", FINGER_CURL)
            bends[base + 3] = finger("f_ring", FINGER_CURL) + finger("f_pinky", FINGER_CURL)
        bends[8] = (("jaw", JAW_OPEN),)
        return cls(STRAIN_CHANNELS, bends)

    @classmethod
    def from_dict(cls, data: dict) -> StrainMap:
        """``{"channels": [...], "bends": {"0": [["thumb.01.L", 0.5], ...], ...}}``"""
        try:
            channels = tuple(str(c) for c in data["channels"])
            bends = {
                int(k): tuple((str(role), float(angle)) for role, angle in v)
                for k, v in data["bends"].items()
            }
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(
                "strain map: expected {'channels': [names], 'bends': {channel index: "
                f"[[bone role, radians], ...]}} ({err})"
            ) from None
        for k in bends:
            if not 0 <= k < len(channels):
                raise ValueError(f"strain map: channel {k} is not one of 0..{len(channels) - 1}")
        return cls(channels, bends)

    def to_dict(self) -> dict:
        return {
            "channels": list(self.channels),
            "bends": {str(k): [list(b) for b in v] for k, v in self.bends.items()},
        }


def strain_to_curl(raw: np.ndarray, open_raw: np.ndarray, closed_raw: np.ndarray) -> np.ndarray:
    """Curl in [0, 1] (N, C) from raw strain (N, C) and per-channel open/closed values."""
    span = np.asarray(closed_raw, dtype=float) - np.asarray(open_raw, dtype=float)
    # np.minimum(np.maximum()) rather than np.clip: the same values, without np.clip's
    # Python-level overhead (a live frame calls this once per frame).
    return np.minimum(np.maximum((np.asarray(raw, dtype=float) - open_raw) / span, 0.0), 1.0)
