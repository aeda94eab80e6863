"""Rotations on plain floats, one record or one live frame at a time (no numpy overhead).

The one float quaternion module of the project: the bridge's device parsers and
emulators and the retargeting core's live path (:mod:`lucy_live.addon.core.solver.live`)
all use it. Its array twin is :mod:`.rotation_arrays`; each function here
follows its twin operation by operation (same formulas, same guards), so the two agree
to rounding (``tests/addon/core/test_scalar.py`` holds them together).

Quaternions are ``(w, x, y, z)`` tuples of floats, unit length, rotating column vectors
actively: ``quat_multiply(a, b)`` applies ``b`` first. Vectors are ``(x, y, z)``.

**Degenerate input, one rule.** A quaternion whose length is below 1e-12 or not finite
has no direction: :func:`quat_normalise` returns the identity for it, exactly as the
array module's ``normalise`` does, and never raises. Code that must *reject* such a
reading instead (a device parser meeting a zero quaternion on the wire, a studio config)
asks :func:`quat_has_direction` first. Normalising never changes the sign;
:func:`quat_positive_w` picks the w >= 0 form where a canonical sign is wanted.

Euler angles follow the tracker convention shared by Polhemus and Ascension: azimuth
about Z, then elevation about Y, then roll about X (intrinsic Z-Y'-X''), in degrees; the
rotation matrix is ``Rz(azimuth) @ Ry(elevation) @ Rx(roll)``.
"""

from __future__ import annotations

import math

Quaternion = tuple[float, float, float, float]
Vector = tuple[float, float, float]

IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)
EPSILON = 1e-12
"""Lengths below this are zero (the array module's ``_EPS``)."""


def vector_unit(v: Vector) -> Vector:
    """``v`` over its length; a zero vector stays zero (as ``quaternions.unit``)."""
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z)
    if n < EPSILON:
        n = EPSILON
    return (x / n, y / n, z / n)


def vector_cross(a: Vector, b: Vector) -> Vector:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def quat_has_direction(q) -> bool:
    """Whether ``q`` can be normalised: finite, with length of at least 1e-12."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return EPSILON < n < math.inf


def quat_normalise(q) -> Quaternion:
    """Unit quaternion of the same sign; degenerate input gives the identity (see the
    module docstring)."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if EPSILON < n < math.inf:
        return (w / n, x / n, y / n, z / n)
    return IDENTITY


def quat_conjugate(q: Quaternion) -> Quaternion:
    """Inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_positive_w(q: Quaternion) -> Quaternion:
    """The same rotation with w >= 0."""
    return (-q[0], -q[1], -q[2], -q[3]) if q[0] < 0.0 else q


def quat_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product ``a * b``: rotate by ``b`` first, then by ``a``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_rotate(q: Quaternion, v: Vector) -> Vector:
    """``R(q) @ v`` for a unit quaternion ``q``."""
    w, x, y, z = q
    a, b, c = v
    # v + 2w (u x v) + 2 u x (u x v), u = (x, y, z), as quaternions.rotate.
    t0 = y * c - z * b
    t1 = z * a - x * c
    t2 = x * b - y * a
    return (
        a + 2.0 * (w * t0 + (y * t2 - z * t1)),
        b + 2.0 * (w * t1 + (z * t0 - x * t2)),
        c + 2.0 * (w * t2 + (x * t1 - y * t0)),
    )


def quat_rotate_inverse(q: Quaternion, v: Vector) -> Vector:
    """``R(q).T @ v``."""
    return quat_rotate((q[0], -q[1], -q[2], -q[3]), v)


def quat_from_axis_angle(axis: Vector, angle: float) -> Quaternion:
    """Rotation of ``angle`` radians about ``axis`` (any length; zero gives identity)."""
    n = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    if n < EPSILON:
        return IDENTITY
    half = 0.5 * angle
    s = math.sin(half)
    return (math.cos(half), axis[0] / n * s, axis[1] / n * s, axis[2] / n * s)


def quat_from_two_vectors(a: Vector, b: Vector) -> Quaternion:
    """The smallest rotation taking direction ``a`` to direction ``b`` (half a turn about
    X or Z made perpendicular, for opposite directions, as the numpy version)."""
    a0, a1, a2 = vector_unit(a)
    b0, b1, b2 = vector_unit(b)
    d = a0 * b0 + a1 * b1 + a2 * b2
    w, x, y, z = 1.0 + d, a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    if d < 0.0 and x * x + y * y + z * z <= 1e-24:  # truly opposite (as the numpy version)
        helper = (1.0, 0.0, 0.0) if abs(a0) < 0.9 else (0.0, 0.0, 1.0)
        return quat_normalise((0.0, *vector_unit(vector_cross((a0, a1, a2), helper))))
    # quat_normalise((1 + d, a x b)), inlined: this is the live path's most frequent call.
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n > EPSILON:
        return (w / n, x / n, y / n, z / n)
    return IDENTITY


def quat_frame_rotation(
    from_axis: Vector, from_normal: Vector, to_axis: Vector, to_normal: Vector
) -> Quaternion:
    """The rotation taking frame (axis, normal) onto (axis, normal): a swing of the axis,
    then a twist about it (as :func:`.quaternions.frame_rotation`)."""
    swing = quat_from_two_vectors(from_axis, to_axis)
    n0, n1, n2 = quat_rotate(swing, from_normal)  # the from-normal, swung
    a0, a1, a2 = vector_unit(to_axis)
    m0, m1, m2 = to_normal
    sine = (n1 * m2 - n2 * m1) * a0 + (n2 * m0 - n0 * m2) * a1 + (n0 * m1 - n1 * m0) * a2
    cosine = n0 * m0 + n1 * m1 + n2 * m2
    return quat_multiply(quat_from_axis_angle((a0, a1, a2), math.atan2(sine, cosine)), swing)


def quat_slerp(a: Quaternion, b: Quaternion, t: float) -> Quaternion:
    """Spherical interpolation from ``a`` (t = 0) to ``b`` (t = 1), shortest path."""
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if d < 0.0:
        b = (-b[0], -b[1], -b[2], -b[3])
    d = abs(d)
    theta = math.acos(min(d, 1.0))
    sin_theta = math.sin(theta)
    if sin_theta < 1e-6:
        wa, wb = 1.0 - t, t
    else:
        wa = math.sin((1.0 - t) * theta) / sin_theta
        wb = math.sin(t * theta) / sin_theta
    return quat_normalise(tuple(wa * p + wb * q for p, q in zip(a, b, strict=True)))


def quat_yaw_only(q: Quaternion) -> Quaternion:
    """The rotation about +Z alone that turns -Y the way ``q`` does."""
    forward = quat_rotate(q, (0.0, -1.0, 0.0))
    return quat_from_axis_angle((0.0, 0.0, 1.0), math.atan2(forward[0], -forward[1]))


def quat_from_euler_deg(azimuth: float, elevation: float, roll: float) -> Quaternion:
    """Quaternion (w, x, y, z) of tracker Euler angles in degrees (Z, then Y, then X)."""
    hz = math.radians(azimuth) * 0.5
    hy = math.radians(elevation) * 0.5
    hx = math.radians(roll) * 0.5
    cz, sz = math.cos(hz), math.sin(hz)
    cy, sy = math.cos(hy), math.sin(hy)
    cx, sx = math.cos(hx), math.sin(hx)
    return (
        cz * cy * cx + sz * sy * sx,
        cz * cy * sx - sz * sy * cx,
        cz * sy * cx + sz * cy * sx,
        sz * cy * cx - cz * sy * sx,
    )


def euler_deg_from_quat(q: Quaternion) -> tuple[float, float, float]:
    """Tracker Euler angles (azimuth, elevation, roll) in degrees of a unit quaternion.

    Elevation is in [-90, 90]; azimuth and roll in (-180, 180].
    """
    w, x, y, z = q
    sin_elevation = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    elevation = math.degrees(math.asin(sin_elevation))
    azimuth = math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    roll = math.degrees(math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))
    return azimuth, elevation, roll


def quat_angle_deg(a: Quaternion, b: Quaternion) -> float:
    """Angle in degrees of the rotation between two unit quaternions (sign-insensitive).

    Uses atan2 of the relative rotation's vector and scalar parts: ``acos`` of the dot
    product loses all precision for small angles (float32 noise of 1e-7 reads as 0.04 deg).
    """
    w, x, y, z = quat_multiply(quat_conjugate(a), b)
    return math.degrees(2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))
