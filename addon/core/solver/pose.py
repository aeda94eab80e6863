"""The solver's result: the character's pose over N frames."""

from __future__ import annotations

import numpy as np

from ....common import rotation_arrays as quat
from ..character import Character


class CharacterPose:
    """The character's pose over N frames.

    ``rotations`` (N, B, 4): each bone's world (armature-space) rotation *relative to its
    rest* (w, x, y, z), so a bone's pose matrix is ``R(rotations) @ rest_matrix``;
    ``hips_position`` (N, 3): the hips bone head in armature space (metres). IK targets
    for rigs driven by constraints: ``ik_targets`` (N, 4, 3) wrist L/R, ankle L/R;
    ``ik_poles`` (N, 4, 3) pole points; ``ik_orientations`` (N, 4, 4) hand/foot deltas.
    """

    def __init__(
        self,
        character: Character,
        rotations: np.ndarray,
        hips_position: np.ndarray,
        ik_targets: np.ndarray,
        ik_poles: np.ndarray,
        planted: np.ndarray,
    ) -> None:
        self.character = character
        self.rotations = rotations
        self.hips_position = hips_position
        self.ik_targets = ik_targets
        self.ik_poles = ik_poles
        self.planted = planted
        self._heads: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.hips_position)

    def bone_heads(self) -> np.ndarray:
        """World positions (N, B, 3) of every bone head by forward kinematics."""
        if self._heads is None:
            c = self.character
            n = len(self)
            heads = np.zeros((n, len(c.bone_names), 3))
            hips = c.roles["hips"]
            for b, parent in enumerate(c.parents):
                if parent < 0 or b == hips:
                    # Bones above the hips (controls) stay at rest relative to the hips.
                    heads[:, b] = self.hips_position + (c.rest_heads[b] - c.rest_heads[hips])
                    continue
                offset = c.rest_heads[b] - c.rest_heads[parent]
                heads[:, b] = heads[:, parent] + quat.rotate(self.rotations[:, parent], offset)
            self._heads = heads
        return self._heads

    def landmarks(self, names=None) -> dict[str, np.ndarray]:
        """World landmark positions, name -> (N, 3) metres."""
        c = self.character
        heads = self.bone_heads()
        out = {}
        for i, name in enumerate(c.landmark_names):
            if names is not None and name not in names:
                continue
            b = c.landmark_bones[i]
            offset = c.landmark_rest[i] - c.rest_heads[b]
            out[name] = heads[:, b] + quat.rotate(self.rotations[:, b], offset)
        return out

    def local_rotations(self) -> np.ndarray:
        """Blender pose-bone rotations (N, B, 4) (``rotation_quaternion``, w x y z):
        ``rest^-1 * parent_delta^-1 * delta * rest`` for each bone."""
        c = self.character
        rest = c.rest_orientations
        parent_delta = np.where(
            (c.parents >= 0)[None, :, None],
            self.rotations[:, np.maximum(c.parents, 0)],
            quat.IDENTITY,
        )
        relative = quat.multiply(quat.conjugate(parent_delta), self.rotations)
        return quat.positive_w(quat.multiply(quat.multiply(quat.conjugate(rest), relative), rest))
