"""The character frame: where an armature's own space meets the core's.

The core works in metres, Z up, the character facing -Y with the floor at Z = 0 (see
:mod:`.character`). Armatures do not all live there: an FBX import (Mixamo) keeps its
bones in centimetres with Y up and puts a 90-degree turn and a 0.01 scale on the
object; a BVH import hangs the skeleton from the hips at the armature's origin. A
:class:`CharacterFrame` is the similarity transform between the two::

    p_character = scale * rotate(rotation, p_armature) + offset

It is built from the rotation and scale of the object's world matrix (so the object's
own location and the studio position stay apart), a turn about the up axis for a rig
that does not face -Y as it stands (:meth:`CharacterFrame.turned`, the yaw found from
its anatomy by :mod:`.facing`), and an offset that puts the rest soles on the floor.
Positions in metres, quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...common import rotation_arrays as quat

# A rig whose lowest foot point is this close above its origin already stands on it.
STANDING_TOLERANCE = 0.05  # metres


@dataclass(frozen=True)
class CharacterFrame:
    """``p_character = scale * rotate(rotation, p_armature) + offset`` (metres)."""

    rotation: np.ndarray = field(default_factory=lambda: np.array(quat.IDENTITY, float))
    scale: float = 1.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def is_identity(self) -> bool:
        return (
            abs(self.scale - 1.0) < 1e-9
            and float(np.abs(self.offset).max()) < 1e-9
            and float(quat.angle(np.asarray(self.rotation, float))) < 1e-9
        )

    @classmethod
    def from_matrix(cls, matrix: np.ndarray, tolerance: float = 1e-4) -> CharacterFrame:
        """The rotation and uniform scale of a 4x4 (or 3x3) world matrix; raises
        ``ValueError`` for a non-uniform scale, a shear or a mirror."""
        m = np.asarray(matrix, float)[:3, :3]
        scales = np.linalg.norm(m, axis=0)
        scale = float(scales.mean())
        if scale <= 0 or np.ptp(scales) > tolerance * scale:
            raise ValueError(
                f"armature object scale {tuple(np.round(scales, 6))}: expected a uniform "
                "scale (apply the scale, Ctrl+A, or make it the same on X, Y and Z)"
            )
        r = m / scale
        if np.abs(r.T @ r - np.eye(3)).max() > 10 * tolerance or np.linalg.det(r) < 0:
            raise ValueError("armature object matrix is sheared or mirrored: apply it first")
        return cls(quat.from_matrix(r), scale, np.zeros(3))

    def turned(self, yaw: float) -> CharacterFrame:
        """This frame followed by a turn of ``yaw`` radians about +Z (the character frame's
        up): a rig that faces +Y as it stands (a VRM 0.x after glTF import) is turned by
        pi to face -Y. The turn composes with the object's rotation; the offset turns too."""
        if not yaw:
            return self
        turn = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), float(yaw))
        return CharacterFrame(
            quat.multiply(turn, np.asarray(self.rotation, float)),
            self.scale,
            quat.rotate(turn, np.asarray(self.offset, float)),
        )

    def standing_on_floor(self, lowest_foot_z: float) -> CharacterFrame:
        """This frame with the offset that puts the lowest rest foot point (character
        frame Z without offset, metres) on the floor, unless it nearly is already."""
        if 0.0 <= lowest_foot_z <= STANDING_TOLERANCE:
            return self
        return CharacterFrame(self.rotation, self.scale, np.array([0.0, 0.0, -lowest_foot_z]))

    # ----------------------------------------------------------------------------------
    def points_to_character(self, points: np.ndarray) -> np.ndarray:
        """Armature-space points (..., 3) to the character frame."""
        return self.scale * quat.rotate(self.rotation, np.asarray(points, float)) + self.offset

    def points_to_armature(self, points: np.ndarray) -> np.ndarray:
        """Character-frame points (..., 3) to armature space."""
        return quat.rotate_inverse(
            self.rotation, (np.asarray(points, float) - self.offset) / self.scale
        )

    def orientations_to_character(self, q: np.ndarray) -> np.ndarray:
        """Armature-space orientations (..., 4), e.g. rest bone matrices, to the frame."""
        return quat.multiply(self.rotation, np.asarray(q, float))

    def deltas_to_armature(self, deltas: np.ndarray) -> np.ndarray:
        """Changes from rest (..., 4) expressed in the character frame (``Q = delta * R``)
        to the same changes in armature space."""
        inverse = quat.conjugate(self.rotation)
        return quat.multiply(quat.multiply(inverse, np.asarray(deltas, float)), self.rotation)
