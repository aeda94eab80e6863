"""Normalised extremity positions, the paper's comparable coordinates.

Five extremities: both hands (their palm centres) relative to the neck base, both feet
(ankles) relative to the waist, and the head (its point at the top of the neck) relative
to the neck base; always in the parent segment's rotated frame (chest for hands and head,
pelvis for feet), so the values describe the pose, not where the body stands.

Each axis is made comparable across bodies: the offset from the limb's root (shoulder or
hip joint; the neck base for the head) divided by the limb length. Axis x is sideways,
*outward* positive for each side (hand under the shoulder = 0, arm spread out = 1,
crossing towards the other side negative); y is forward (towards -Y) positive; z is up.
So a hanging arm is (0, 0, -1), an arm straight forward (0, 1, 0), overhead (0, 0, 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

EXTREMITIES: Final = ("hand.L", "hand.R", "foot.L", "foot.R", "head")
AXES: Final = ("x", "y", "z")

# Per extremity and axis, the sign that makes "outward" (+X on the left, -X on the right)
# and "forward" (-Y) positive.
AXIS_SIGNS: Final = np.array(
    [[1.0, -1.0, 1.0], [-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [-1.0, -1.0, 1.0], [1.0, -1.0, 1.0]]
)


@dataclass(frozen=True)
class LimbFrames:
    """Where each extremity's limb starts and how long it is, in one body (metres).

    ``roots`` (5, 3): shoulder L/R relative to the neck base, hip L/R relative to the
    waist, zero for the head; ``lengths`` (5,): arm (shoulder to wrist), leg (hip to
    ankle), neck (neck base to head point). Reference-pose frame (studio axes).
    """

    roots: np.ndarray
    lengths: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.roots) != (5, 3) or np.shape(self.lengths) != (5,):
            raise ValueError("LimbFrames needs roots (5, 3) and lengths (5,) in metres")
        if not np.all(np.asarray(self.lengths) > 0):
            raise ValueError(f"LimbFrames lengths must be positive metres, got {self.lengths}")

    def normalise(self, relative: np.ndarray) -> np.ndarray:
        """Normalised values (..., 5, 3) from positions relative to each extremity's
        parent point (..., 5, 3), metres, parent segment frame."""
        return (relative - self.roots) * AXIS_SIGNS / self.lengths[:, None]

    def denormalise(self, normalised: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`normalise`: positions relative to the parent point."""
        return normalised * AXIS_SIGNS * self.lengths[:, None] + self.roots


def performer_limb_frames(profile) -> LimbFrames:
    """Limb frames of a :class:`~.profile.PerformerProfile`."""
    off = profile.offsets
    roots = np.array(
        [off["shoulder.L"], off["shoulder.R"], off["hip.L"], off["hip.R"], np.zeros(3)]
    )
    arm, leg = profile.arm_length, profile.leg_length
    neck = float(np.linalg.norm(off["head"]))
    return LimbFrames(roots, np.array([arm, arm, leg, leg, neck]))


def character_limb_frames(character) -> LimbFrames:
    """Limb frames of a :class:`~.character.Character` (its rest pose)."""
    neck = character.neck_base
    waist = character.waist
    roots = np.array(
        [
            character.head("upper_arm.L") - neck,
            character.head("upper_arm.R") - neck,
            character.head("thigh.L") - waist,
            character.head("thigh.R") - waist,
            np.zeros(3),
        ]
    )
    lengths = np.array(
        [
            character.upper_arm("L") + character.forearm("L"),
            character.upper_arm("R") + character.forearm("R"),
            character.thigh("L") + character.shank("L"),
            character.thigh("R") + character.shank("R"),
            float(np.linalg.norm(character.head("head") - neck)),
        ]
    )
    return LimbFrames(roots, lengths)
