"""Rotation utilities on numpy arrays, vectorised over any leading axes.

Quaternions are (w, x, y, z), unit length, and rotate column vectors actively:
``rotate(q, v)`` is ``R(q) @ v``. ``multiply(a, b)`` applies ``b`` first, then ``a``
(the same order as matrices). Angles are radians. Every function accepts arrays of shape
``(..., 4)`` / ``(..., 3)`` and broadcasts the leading axes, so one call handles one live
frame or a whole take.

This is the one implementation for both programs (the bridge's performers and the
add-on's core import it from here). Its float twin, one record at a time, is
:mod:`.rotation_floats`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "IDENTITY",
    "angle",
    "angle_between",
    "conjugate",
    "cross",
    "frame_rotation",
    "from_axis_angle",
    "from_basis",
    "from_matrix",
    "from_rotation_vector",
    "from_two_vectors",
    "multiply",
    "normalise",
    "positive_w",
    "rotate",
    "rotate_inverse",
    "slerp",
    "to_matrix",
    "to_rotation_vector",
    "unit",
    "yaw_of",
    "yaw_only",
]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

_EPS = 1e-12
# Below this many quaternions (or vectors) per operand, fewer but fancier numpy calls win:
# a live frame pays numpy's per-call cost, a take pays per element.
_SMALL = 64


def _sum_last(x: np.ndarray) -> np.ndarray:
    """Sum over the last axis, kept (``np.sum(x, axis=-1, keepdims=True)`` without the
    Python wrapper's cost, which is most of the time on a live frame's tiny arrays)."""
    return np.add.reduce(x, -1, keepdims=True)


def normalise(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z); zero-length input becomes the identity."""
    q = np.asarray(q, dtype=float)
    norm = np.sqrt(_sum_last(q * q))
    if (norm > _EPS).all():  # the usual case, without the select (same numbers)
        return q / norm
    return np.where(norm > _EPS, q / np.maximum(norm, _EPS), IDENTITY)


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse rotation of unit quaternions (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    return q * _CONJUGATE


_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of vectors (..., 3), broadcast (much faster than ``np.cross`` on the
    small arrays of a live frame)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size + b.size <= 6 * _SMALL:
        return np.subtract(
            np.multiply(a.take(_NEXT, -1), b.take(_AFTER, -1)),
            np.multiply(a.take(_AFTER, -1), b.take(_NEXT, -1)),
        )
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


_NEXT = np.array([1, 2, 0])
_AFTER = np.array([2, 0, 1])


def _product_table() -> np.ndarray:
    """(4, 16): the Hamilton product as a linear map of the outer product a_j b_k."""
    table = np.zeros((4, 4, 4))
    signs = {  # (j, k) -> (component, sign) for basis quaternions 1, i, j, k
        (0, 0): (0, 1), (0, 1): (1, 1), (0, 2): (2, 1), (0, 3): (3, 1),
        (1, 0): (1, 1), (1, 1): (0, -1), (1, 2): (3, 1), (1, 3): (2, -1),
        (2, 0): (2, 1), (2, 1): (3, -1), (2, 2): (0, -1), (2, 3): (1, 1),
        (3, 0): (3, 1), (3, 1): (2, 1), (3, 2): (1, -1), (3, 3): (0, -1),
    }  # fmt: skip
    for (j, k), (i, sign) in signs.items():
        table[i, j, k] = sign
    return table.reshape(4, 16).T.copy()


_PRODUCT = _product_table()


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (rotate by ``b``, then by ``a``); (w, x, y, z)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size + b.size <= 8 * _SMALL:
        outer = a[..., :, None] * b[..., None, :]
        return outer.reshape((*outer.shape[:-2], 16)) @ _PRODUCT
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def _matrix_table() -> np.ndarray:
    """(16, 9): the rotation matrix minus the identity, ``R - I = 2 (u u^T - |u|^2 I +
    w [u]x)`` (u = (x, y, z)), as a linear map of the outer product q_j q_k."""
    table = np.zeros((4, 4, 3, 3))
    w, x, y, z = range(4)
    entries = {
        (0, 0): ((y, y, -2), (z, z, -2)),
        (0, 1): ((x, y, 2), (w, z, -2)),
        (0, 2): ((x, z, 2), (w, y, 2)),
        (1, 0): ((x, y, 2), (w, z, 2)),
        (1, 1): ((x, x, -2), (z, z, -2)),
        (1, 2): ((y, z, 2), (w, x, -2)),
        (2, 0): ((x, z, 2), (w, y, -2)),
        (2, 1): ((y, z, 2), (w, x, 2)),
        (2, 2): ((x, x, -2), (y, y, -2)),
    }
    for (row, col), terms in entries.items():
        for j, k, coefficient in terms:
            table[j, k, row, col] = coefficient
    return table.reshape(16, 9)


_MATRIX = _matrix_table()
_IDENTITY_3 = np.eye(3).reshape(9)


def _small_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of a few unit quaternions in four numpy calls."""
    outer = q[..., :, None] * q[..., None, :]
    flat = outer.reshape((*q.shape[:-1], 16)) @ _MATRIX + _IDENTITY_3
    return flat.reshape((*q.shape[:-1], 3, 3))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4), (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.size + v.size <= 8 * _SMALL:
        # A live frame: one matrix product instead of two cross products (fewer calls).
        return (_small_matrices(q) @ v[..., None])[..., 0]
    w = q[..., :1]
    u = q[..., 1:]
    # v' = v + 2w (u x v) + 2 u x (u x v): fewer operations than building matrices.
    uv = cross(u, v)
    return v + 2.0 * (w * uv + cross(u, uv))


def rotate_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` by the inverse of ``q``: ``R(q).T @ v``."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.size + v.size <= 8 * _SMALL:
        return (v[..., None, :] @ _small_matrices(q))[..., 0, :]
    return rotate(conjugate(q), v)


def from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) for a rotation of ``angle`` radians about ``axis``.

    ``axis`` (..., 3) need not be unit length; a zero axis gives the identity.
    """
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    norm = np.sqrt(_sum_last(axis * axis))
    zero = norm < _EPS
    half = 0.5 * angle
    out = np.empty((*np.broadcast(norm[..., 0], half).shape, 4))
    if not zero.any():  # the usual case: skip the selects (a live frame pays per call)
        out[..., 0] = np.cos(half)
        out[..., 1:] = axis / norm * np.sin(half)[..., None]
        return out
    unit = np.where(zero, 0.0, axis / np.maximum(norm, _EPS))
    out[..., 0] = np.where(zero[..., 0], 1.0, np.cos(half))
    out[..., 1:] = unit * np.sin(half)[..., None]
    return out


def from_rotation_vector(rotvec: np.ndarray) -> np.ndarray:
    """Quaternions from rotation vectors (axis times angle in radians), shape (..., 3)."""
    rotvec = np.asarray(rotvec, dtype=float)
    return from_axis_angle(rotvec, np.linalg.norm(rotvec, axis=-1))


def to_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (axis times angle, radians, angle in [0, pi]) of quaternions."""
    q = positive_w(np.asarray(q, dtype=float))
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    scale = np.where(s > _EPS, angle / np.maximum(s, _EPS), 2.0)
    return q[..., 1:] * scale[..., None]


def angle(q: np.ndarray) -> np.ndarray:
    """Rotation angle in radians, in [0, pi], of unit quaternions."""
    q = np.asarray(q, dtype=float)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    return 2.0 * np.arctan2(s, np.abs(q[..., 0]))


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in radians of the rotation taking orientation ``a`` to ``b``."""
    return angle(multiply(conjugate(a), b))


def positive_w(q: np.ndarray) -> np.ndarray:
    """The same rotations with w >= 0 (q and -q are the same rotation)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) from rotation matrices (..., 3, 3) (Shepperd's method)."""
    m = np.asarray(m, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    candidates = np.stack(
        (
            np.stack(
                (
                    1.0 + trace,
                    m[..., 2, 1] - m[..., 1, 2],
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] - m[..., 0, 1],
                ),
                axis=-1,
            ),
            np.stack(
                (
                    m[..., 2, 1] - m[..., 1, 2],
                    1.0 + m00 - m11 - m22,
                    m[..., 0, 1] + m[..., 1, 0],
                    m[..., 0, 2] + m[..., 2, 0],
                ),
                axis=-1,
            ),
            np.stack(
                (
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 0, 1] + m[..., 1, 0],
                    1.0 - m00 + m11 - m22,
                    m[..., 1, 2] + m[..., 2, 1],
                ),
                axis=-1,
            ),
            np.stack(
                (
                    m[..., 1, 0] - m[..., 0, 1],
                    m[..., 0, 2] + m[..., 2, 0],
                    m[..., 1, 2] + m[..., 2, 1],
                    1.0 - m00 - m11 + m22,
                ),
                axis=-1,
            ),
        ),
        axis=-2,
    )
    # Pick, per rotation, the candidate with the largest pivot: numerically stable.
    pivots = np.stack((trace, m00, m11, m22), axis=-1)
    best = np.argmax(pivots, axis=-1)
    chosen = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    return positive_w(normalise(chosen))


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        axis=-2,
    )


_OPPOSITE_SQ = 1e-24
"""Squared length of ``a x b`` (unit vectors) below which directions count as opposite."""


def from_two_vectors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction ``a`` to direction ``b`` (..., 3).

    For opposite directions the rotation is half a turn about an axis perpendicular to
    ``a`` (any such axis is equally small; this one is chosen deterministically).
    """
    a, b = unit(a), unit(b)
    d = _sum_last(a * b)
    q = np.empty((*d.shape[:-1], 4))  # a and b broadcast (np.broadcast_arrays is slow)
    q[..., :1] = 1.0 + d
    q[..., 1:] = cross(a, b)
    # Only truly opposite directions lack an axis: nearly opposite ones still have a good
    # one in a x b (1 + d is tiny there, but normalising (1 + d, a x b) keeps the angle),
    # and replacing it by an arbitrary axis would miss b by the near-miss angle.
    opposite = (d[..., 0] < 0.0) & (_sum_last(q[..., 1:] * q[..., 1:])[..., 0] <= _OPPOSITE_SQ)
    if opposite.any():
        a = np.broadcast_to(a, (*d.shape[:-1], 3))
        # Opposite vectors: half a turn about whichever of X or Z is less parallel to a.
        a_opp = a[opposite]
        helper = np.where(np.abs(a_opp[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
        q[opposite] = np.concatenate((np.zeros((len(a_opp), 1)), unit(cross(a_opp, helper))), -1)
    return normalise(q)


def frame_rotation(
    from_axis: np.ndarray, from_normal: np.ndarray, to_axis: np.ndarray, to_normal: np.ndarray
) -> np.ndarray:
    """The rotation taking the frame (unit ``from_axis``, perpendicular unit
    ``from_normal``) onto (``to_axis``, ``to_normal``): a swing of the axis, then a twist
    about it. (Cheaper than building both bases as matrices.)"""
    swing = from_two_vectors(from_axis, to_axis)
    turned = rotate(swing, from_normal)
    axis = unit(to_axis)
    sine = np.add.reduce(cross(turned, to_normal) * axis, -1)
    cosine = np.add.reduce(turned * to_normal, -1)
    twist = from_axis_angle(axis, np.arctan2(sine, cosine))
    return multiply(twist, swing)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Spherical interpolation from ``a`` (t = 0) to ``b`` (t = 1), shortest path.

    ``t`` broadcasts against the leading axes (a scalar or an array of shape (...)).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    d = _sum_last(a * b)
    b = np.where(d < 0.0, -b, b)
    d = np.abs(d)
    theta = np.arccos(np.minimum(d, 1.0))  # d >= 0 here
    sin_theta = np.sin(theta)
    close = sin_theta < 1e-6
    safe_sin = np.where(close, 1.0, sin_theta)
    wa = np.where(close, 1.0 - t, np.sin((1.0 - t) * theta) / safe_sin)
    wb = np.where(close, t, np.sin(t * theta) / safe_sin)
    return normalise(wa * a + wb * b)


def unit(v: np.ndarray) -> np.ndarray:
    """Unit vectors along ``v`` (..., 3); zero vectors stay zero."""
    v = np.asarray(v, dtype=float)
    return v / np.maximum(np.sqrt(_sum_last(v * v)), _EPS)


def yaw_of(q: np.ndarray) -> np.ndarray:
    """Heading in radians about +Z of orientations (w, x, y, z).

    The angle of the rotated forward axis (-Y) in the XY plane, relative to -Y,
    counter-clockwise seen from above: a positive yaw turns a -Y facing figure towards
    its left (+X).
    """
    forward = rotate(q, np.array([0.0, -1.0, 0.0]))
    return np.arctan2(forward[..., 0], -forward[..., 1])


def yaw_only(q: np.ndarray) -> np.ndarray:
    """The rotation about +Z alone that turns -Y the way ``q`` turns it (tilt removed)."""
    return from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw_of(q))


def from_basis(y_axis: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """Orientation whose local Y axis is ``y_axis`` and local Z is ``z_hint`` made
    perpendicular to it (Blender's bone convention: Y along the bone, Z its roll)."""
    y = unit(y_axis)
    z = unit(z_hint - np.sum(z_hint * y, axis=-1, keepdims=True) * y)
    x = cross(y, z)
    return from_matrix(np.stack((x, y, z), axis=-1))
