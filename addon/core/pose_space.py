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


def _left_matrix(r: np.ndarray) -> np.ndarray:
    """(..., 4, 4) M with ``r * q == M @ q`` for quaternions (w, x, y, z)."""
    w, x, y, z = (r[..., i] for i in range(4))
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, -z, y], -1),
            np.stack([y, z, w, -x], -1),
            np.stack([z, -y, x, w], -1),
        ],
        -2,
    )


def local_channels(
    rotations: np.ndarray,
    heads: np.ndarray,
    rest_rotations: np.ndarray,
    rest_heads: np.ndarray,
    parents: Sequence[int],
    located: Sequence[int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pose-bone channels from armature-space bone orientations and head positions.

    ``rotations`` (N, B, 4) (w, x, y, z) and ``heads`` (N, B, 3) metres: each bone's
    wanted armature-space orientation and head; ``rest_rotations`` (B, 4) and
    ``rest_heads`` (B, 3): the same at rest (``Bone.matrix_local``); ``parents[b]`` the
    parent's index or -1. Returns (rotation_quaternion (N, B, 4), location (N, B, 3)),
    quaternions sign-continuous over frames. Scale is assumed 1. ``located`` limits the
    location channels computed to those bones (the others are returned as zero), since
    most bones of a skeleton only rotate.

    Vectorised over frames and bones; the per-bone constant rest rotations are folded
    into one 4x4 linear map each, which keeps a 10-minute take well under a second.
    """
    rotations = np.asarray(rotations, dtype=float)
    heads = np.asarray(heads, dtype=float)
    rest_rotations = np.asarray(rest_rotations, dtype=float)
    rest_heads = np.asarray(rest_heads, dtype=float)
    parents = np.asarray(parents, dtype=int)
    has_parent = parents >= 0
    p = np.where(has_parent, parents, 0)
    # Each bone's channels act in its rest frame carried by the posed parent:
    #   offset = pose[parent] @ inverse(rest[parent]) @ rest[b]   (rest[b] for a root).
    # With the parent's change from rest  d_p = Q_p * inverse(R_p):
    #   rotation = inverse(d_p * R_b) * Q_b = inverse(R_b) * (inverse(d_p) * Q_b).
    inverse_rest = quat.conjugate(rest_rotations)
    # inverse(d_p) * Q_b = R_p * inverse(Q_p) * Q_b
    relative = quat.multiply(quat.conjugate(rotations[:, p]), rotations)
    relative = np.einsum("bij,nbj->nbi", _left_matrix(rest_rotations[p]), relative)
    relative = np.where(has_parent[None, :, None], relative, rotations)
    rotation = np.einsum("bij,nbj->nbi", _left_matrix(inverse_rest), relative)
    location = np.zeros(heads.shape)
    if located is None:
        located = range(len(parents))
    for b in located:
        if has_parent[b]:
            parent = p[b]
            parent_delta = quat.multiply(rotations[:, parent], inverse_rest[parent])
            offset_rotation = quat.multiply(parent_delta, rest_rotations[b])
            offset_head = heads[:, parent] + quat.rotate(
                parent_delta, rest_heads[b] - rest_heads[parent]
            )
        else:
            offset_rotation = np.broadcast_to(rest_rotations[b], (len(heads), 4))
            offset_head = rest_heads[b]
        location[:, b] = quat.rotate_inverse(offset_rotation, heads[:, b] - offset_head)
    return continuous_quaternions(rotation), location


def local_basis(
    pose: np.ndarray, rest: np.ndarray, parents: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_channels` for 4x4 matrices: ``pose`` (N, B, 4, 4) armature-space
    bone matrices, ``rest`` (B, 4, 4) rest matrices (``Bone.matrix_local``)."""
    pose = np.asarray(pose, dtype=float)
    rest = np.asarray(rest, dtype=float)
    return local_channels(
        quat.from_matrix(pose[..., :3, :3]),
        pose[..., :3, 3],
        quat.from_matrix(rest[:, :3, :3]),
        rest[:, :3, 3],
        parents,
    )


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
