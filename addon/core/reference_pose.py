"""The character in the performer's reference pose, whatever its rest pose.

The core's rotations are changes from the character's rest, and the performer's are
changes from the calibration (reference) pose: standing, arms hanging, palms to the
thighs. Lucy's rest *is* that pose. A rig resting in a T-pose or an A-pose is not: its
hands would keep their rest orientation relative to the studio, so a hanging forearm
would end in a hand still pointing sideways (a wrist bent 60 to 100 degrees).

:func:`reference_pose` turns each arm (the upper arm and everything it carries) about the
shoulder joint by the smallest rotation that makes it hang like the reference pose, and
returns the turned character together with each bone's turn. The solver works on the
turned character; a writer takes its changes back to the rig's own rest with
``delta_rest = delta_reference * turn`` (:meth:`ReferencePose.to_rest`). Bone heads need
nothing: the turn is rigid, so the solver's forward kinematics give the same points.
Nothing is turned for an arm already within :data:`TURN_THRESHOLD` of hanging, so Lucy
is left exactly as she is.

Character frame (metres, Z up, facing -Y, left +X); quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat
from .character import Character

# Shoulder to wrist in the reference pose (left arm; the right is mirrored): straight
# down and a touch out, as a relaxed arm hangs past the hip.
HANGING: Final = quat.unit(np.array([0.035, 0.0, -1.0]))
TURN_THRESHOLD: Final = np.radians(15.0)


@dataclass(frozen=True)
class ReferencePose:
    """The turned character and the turn (B, 4) of each bone from its rest (identity for
    bones that were not turned)."""

    character: Character
    turns: np.ndarray

    @property
    def turned(self) -> bool:
        return bool(np.any(np.abs(self.turns - quat.IDENTITY) > 1e-12))

    def to_rest(self, deltas: np.ndarray) -> np.ndarray:
        """Changes from the reference pose (N, B, 4), world frame, to changes from the
        rig's own rest."""
        if not self.turned:
            return deltas
        return quat.multiply(deltas, self.turns)


def _subtree(character: Character, root: int) -> np.ndarray:
    inside = np.zeros(len(character.parents), bool)
    inside[root] = True
    for b, parent in enumerate(character.parents):  # parents come before children
        if parent >= 0 and inside[parent]:
            inside[b] = True
    return inside


def reference_pose(character: Character) -> ReferencePose:
    """``character`` with its arms turned to hang as in the reference pose."""
    heads = character.rest_heads.copy()
    tails = character.rest_tails.copy()
    orientations = character.rest_orientations.copy()
    landmarks = character.landmark_rest.copy()
    turns = np.tile(quat.IDENTITY, (len(character.bone_names), 1))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        shoulder = character.head(f"upper_arm.{side}")
        reach = character.head(f"hand.{side}") - shoulder
        target = HANGING * np.array([sign, 1.0, 1.0])
        if np.arccos(np.clip(np.dot(quat.unit(reach), target), -1.0, 1.0)) < TURN_THRESHOLD:
            continue
        turn = quat.from_two_vectors(quat.unit(reach), target)
        inside = _subtree(character, character.roles[f"upper_arm.{side}"])
        heads[inside] = shoulder + quat.rotate(turn, heads[inside] - shoulder)
        tails[inside] = shoulder + quat.rotate(turn, tails[inside] - shoulder)
        orientations[inside] = quat.multiply(turn, orientations[inside])
        turns[inside] = turn
        carried = inside[character.landmark_bones]
        landmarks[carried] = shoulder + quat.rotate(turn, landmarks[carried] - shoulder)
    turned = replace(
        character,
        rest_heads=heads,
        rest_tails=tails,
        rest_orientations=orientations,
        landmark_rest=landmarks,
    )
    return ReferencePose(turned, turns)
