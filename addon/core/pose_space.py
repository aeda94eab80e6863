"""From armature-space bone transforms to Blender pose-bone channels (numpy only).

Blender composes a pose bone's armature-space matrix as::

    pose[b] = pose[parent] @ inverse(rest[parent]) @ rest[b] @ basis[b]

where ``rest`` is the bone's rest matrix in armature space (``Bone.matrix_local``) and
``basis`` is the bone's own location/rotation channels. Given the armature-space
transforms a solver wants, this inverts that chain for every bone and frame at once, so
the same arrays drive the live rig (``foreach_set``) and a bake (``keyframe_points``).

Shapes: N frames, B bones. Matrices are 4x4 with the translation in the last column
(Blender's convention). Quaternions (w, x, y, z).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import quaternions as quat


def continuous_quaternions(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` (frames) so consecutive quaternions have dot >= 0.

    q and -q are the same rotation, but keys that jump between them make the curves
    interpolate the long way round: a visible flip between two frames.
    """
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q.copy(), 0, axis)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.where(dots < 0.0, -1.0, 1.0)
    signs = np.concatenate([np.ones_like(flips[:1]), np.cumprod(flips, axis=0)], axis=0)
    return np.moveaxis(q * signs[..., None], 0, axis)


def matrices_from(rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    """4x4 matrices (..., 4, 4) from quaternions (..., 4) and translations (..., 3)."""
    rotations = np.asarray(rotations, dtype=float)
    out = np.zeros((*rotations.shape[:-1], 4, 4))
    out[..., :3, :3] = quat.to_matrix(rotations)
    out[..., :3, 3] = translations
    out[..., 3, 3] = 1.0
    return out


def local_basis(
    pose: np.ndarray, rest: np.ndarray, parents: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Pose-bone channels that give armature-space matrices ``pose`` (N, B, 4, 4).

    ``rest`` (B, 4, 4) are the rest matrices (``Bone.matrix_local``); ``parents[b]`` is
    the index of bone b's parent, or -1. Returns (rotation_quaternion (N, B, 4),
    location (N, B, 3)), quaternions sign-continuous over frames. Scale is assumed 1.
    """
    pose = np.asarray(pose, dtype=float)
    rest = np.asarray(rest, dtype=float)
    rest_inverse = np.linalg.inv(rest)
    offset = np.empty_like(pose)
    for b, parent in enumerate(parents):
        if parent < 0:
            offset[:, b] = rest[b]
        else:
            # pose[parent] @ inverse(rest[parent]) @ rest[b], for all frames at once
            offset[:, b] = pose[:, parent] @ (rest_inverse[parent] @ rest[b])
    basis = np.linalg.inv(offset) @ pose
    rotation = continuous_quaternions(quat.from_matrix(basis[..., :3, :3]))
    return rotation, basis[..., :3, 3]


def armature_pose(
    rotation: np.ndarray, location: np.ndarray, rest: np.ndarray, parents: Sequence[int]
) -> np.ndarray:
    """The forward direction of :func:`local_basis`: (N, B, 4, 4) armature-space matrices
    from pose-bone channels, parents evaluated before children (indices in order)."""
    basis = matrices_from(rotation, location)
    rest = np.asarray(rest, dtype=float)
    rest_inverse = np.linalg.inv(rest)
    pose = np.empty_like(basis)
    for b, parent in enumerate(parents):
        if parent < 0:
            pose[:, b] = rest[b] @ basis[:, b]
        else:
            pose[:, b] = pose[:, parent] @ (rest_inverse[parent] @ rest[b]) @ basis[:, b]
    return pose
