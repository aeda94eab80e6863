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

from ...common import rotation_arrays as quat

_CHUNK_FRAMES = 1024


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


class QuaternionContinuity:
    """:func:`continuous_quaternions` over a stream of blocks of frames: each block's signs
    continue from the last one's, so the blocks together get exactly the signs the whole
    stream would (the same flips, multiplied up the same way)."""

    def __init__(self) -> None:
        self.last: np.ndarray | None = None  # the last frame as given (..., 4)
        self.sign: np.ndarray | None = None  # the sign it was given (...)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """``q`` (N, ..., 4) with signs flipped to continue the stream."""
        q = np.asarray(q, dtype=float)
        if len(q) == 0:
            return q.copy()
        if self.last is None:
            dots = np.sum(q[1:] * q[:-1], axis=-1)
            flips = np.where(dots < 0.0, -1.0, 1.0)
            signs = np.concatenate([np.ones_like(q[:1, ..., 0]), np.cumprod(flips, axis=0)])
        else:
            dots = np.sum(q * np.concatenate((self.last[None], q[:-1])), axis=-1)
            flips = np.where(dots < 0.0, -1.0, 1.0)
            signs = np.cumprod(np.concatenate((self.sign[None], flips)), axis=0)[1:]
        self.last = q[-1].copy()
        self.sign = signs[-1].copy()
        return q * signs[..., None]


def matrices_from(rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    """4x4 matrices (..., 4, 4) from quaternions (..., 4) and translations (..., 3)."""
    rotations = np.asarray(rotations, dtype=float)
    out = np.zeros((*rotations.shape[:-1], 4, 4))
    out[..., :3, :3] = quat.to_matrix(rotations)
    out[..., :3, 3] = translations
    out[..., 3, 3] = 1.0
    return out


def _right_matrix(r: np.ndarray) -> np.ndarray:
    """(..., 4, 4) M with ``q * r == M @ q`` for quaternions (w, x, y, z)."""
    w, x, y, z = (r[..., i] for i in range(4))
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, z, -y], -1),
            np.stack([y, -z, w, x], -1),
            np.stack([z, y, -x, w], -1),
        ],
        -2,
    )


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
    deltas: np.ndarray,
    heads: np.ndarray,
    rest_rotations: np.ndarray,
    rest_heads: np.ndarray,
    parents: Sequence[int],
    located: Sequence[int] | None = None,
    continuous: bool = True,
    rotated: Sequence[int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pose-bone channels from each bone's armature-space change from rest, and its head.

    ``deltas`` (N, B, 4) (w, x, y, z): the rotation taking each bone from its rest to its
    wanted armature-space orientation (``Q_b = delta_b * R_b``); ``heads`` (N, B, 3)
    metres: the wanted head positions; ``rest_rotations`` (B, 4) and ``rest_heads``
    (B, 3): the rest pose (``Bone.matrix_local``); ``parents[b]`` the parent's index or
    -1. Returns (rotation_quaternion (N, B, 4), location (N, B, 3)), quaternions
    sign-continuous over frames; scale is assumed 1. ``located`` limits the location
    channels computed to those bones (the others are returned as zero), since most bones
    of a skeleton only rotate. ``continuous`` False leaves the quaternions' signs as the
    conversion gives them (a stream makes them continuous with
    :class:`QuaternionContinuity`). ``rotated`` computes the rotation channels of those
    bones only, returned in that order (N, len(rotated), 4).

    Blender poses a bone as ``pose[parent] @ inverse(rest[parent]) @ rest[b] @ basis``,
    so its rotation channel is ``inverse(R_b) * inverse(delta_parent) * delta_b * R_b``:
    one quaternion product per bone and frame, then a fixed 4x4 map per bone (conjugation
    by its rest rotation). A 10-minute take converts in a fraction of a second.
    """
    deltas = np.asarray(deltas, dtype=float)
    heads = np.asarray(heads, dtype=float)
    rest_rotations = np.asarray(rest_rotations, dtype=float)
    rest_heads = np.asarray(rest_heads, dtype=float)
    parents = np.asarray(parents, dtype=int)
    has_parent = parents >= 0
    p = np.where(has_parent, parents, 0)
    bones = np.arange(len(parents)) if rotated is None else np.asarray(rotated, dtype=int)
    inverse_rest = quat.conjugate(rest_rotations[bones])
    # q -> inverse(R) * q * R, as one 4x4 matrix per bone
    conjugation = _left_matrix(inverse_rest) @ _right_matrix(rest_rotations[bones])
    rotation = np.empty((len(deltas), len(bones), 4))
    parent_of = p[bones]
    root = ~has_parent[bones]
    # In chunks of frames: the temporaries then stay in cache instead of costing a fresh
    # tens-of-megabytes allocation each for a long take (about twice as fast).
    for start in range(0, len(deltas), _CHUNK_FRAMES):
        chunk = deltas[start : start + _CHUNK_FRAMES]
        own = chunk[:, bones]
        relative = quat.multiply(quat.conjugate(chunk[:, parent_of]), own)
        relative[:, root] = own[:, root]
        rotation[start : start + _CHUNK_FRAMES] = (conjugation @ relative[..., None])[..., 0]
    location = np.zeros(heads.shape)
    for b in range(len(parents)) if located is None else located:
        if has_parent[b]:
            parent = p[b]
            offset_rotation = quat.multiply(deltas[:, parent], rest_rotations[b])
            offset_head = heads[:, parent] + quat.rotate(
                deltas[:, parent], rest_heads[b] - rest_heads[parent]
            )
        else:
            offset_rotation = np.broadcast_to(rest_rotations[b], (len(heads), 4))
            offset_head = rest_heads[b]
        location[:, b] = quat.rotate_inverse(offset_rotation, heads[:, b] - offset_head)
    return (continuous_quaternions(rotation) if continuous else rotation), location


def local_basis(
    pose: np.ndarray, rest: np.ndarray, parents: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_channels` for 4x4 matrices: ``pose`` (N, B, 4, 4) armature-space
    bone matrices, ``rest`` (B, 4, 4) rest matrices (``Bone.matrix_local``)."""
    pose = np.asarray(pose, dtype=float)
    rest = np.asarray(rest, dtype=float)
    rest_rotations = quat.from_matrix(rest[:, :3, :3])
    deltas = quat.multiply(quat.from_matrix(pose[..., :3, :3]), quat.conjugate(rest_rotations))
    return local_channels(deltas, pose[..., :3, 3], rest_rotations, rest[:, :3, 3], parents)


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
