"""Vector, quaternion and two-bone IK helpers on Python floats, for one live frame.

The same mathematics as :mod:`.quaternions` and :mod:`.ik`, on tuples instead of arrays:
vectors are ``(x, y, z)`` and quaternions ``(w, x, y, z)`` of Python floats, unit length,
rotating column vectors actively (``multiply(a, b)`` applies ``b`` first). Units: metres,
radians.

Why a second implementation: a live frame (N = 1) pays numpy's per-call cost (about a
microsecond) on arrays of a few elements, while the same arithmetic on floats costs
tens of nanoseconds, so the live solver (:mod:`.live`) runs on these. Each function
follows its numpy twin operation by operation (same formulas, same guards), so the two
agree to rounding; ``tests/addon/core/test_scalar.py`` checks them against each other and
``test_live_frame_equivalence.py`` checks the whole live path against a vectorised take.
"""

from __future__ import annotations

import math

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]

IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)
_EPS = 1e-12


def add(a: Vector, b: Vector) -> Vector:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vector, b: Vector) -> Vector:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vector, s: float) -> Vector:
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a: Vector, b: Vector) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: Vector) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def cross(a: Vector, b: Vector) -> Vector:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def unit(v: Vector) -> Vector:
    """``v`` over its length; a zero vector stays zero (as :func:`.quaternions.unit`)."""
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z)
    if n < _EPS:
        n = _EPS
    return (x / n, y / n, z / n)


def normalise(q: Quaternion) -> Quaternion:
    """Unit quaternion; zero length gives the identity (as :func:`.quaternions.normalise`)."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n > _EPS:
        return (w / n, x / n, y / n, z / n)
    return IDENTITY


def conjugate(q: Quaternion) -> Quaternion:
    return (q[0], -q[1], -q[2], -q[3])


def positive_w(q: Quaternion) -> Quaternion:
    return (-q[0], -q[1], -q[2], -q[3]) if q[0] < 0.0 else q


def multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product ``a * b`` (rotate by ``b``, then by ``a``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def rotate(q: Quaternion, v: Vector) -> Vector:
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


def rotate_inverse(q: Quaternion, v: Vector) -> Vector:
    """``R(q).T @ v``."""
    return rotate((q[0], -q[1], -q[2], -q[3]), v)


def from_axis_angle(axis: Vector, angle: float) -> Quaternion:
    """Rotation of ``angle`` radians about ``axis`` (any length; zero gives identity)."""
    n = norm(axis)
    if n < _EPS:
        return IDENTITY
    half = 0.5 * angle
    s = math.sin(half)
    return (math.cos(half), axis[0] / n * s, axis[1] / n * s, axis[2] / n * s)


def from_two_vectors(a: Vector, b: Vector) -> Quaternion:
    """The smallest rotation taking direction ``a`` to direction ``b`` (half a turn about
    X or Z made perpendicular, for opposite directions, as the numpy version)."""
    a0, a1, a2 = unit(a)
    b0, b1, b2 = unit(b)
    d = a0 * b0 + a1 * b1 + a2 * b2
    w, x, y, z = 1.0 + d, a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    if d < 0.0 and x * x + y * y + z * z <= 1e-24:  # truly opposite (as the numpy version)
        helper = (1.0, 0.0, 0.0) if abs(a0) < 0.9 else (0.0, 0.0, 1.0)
        return normalise((0.0, *unit(cross((a0, a1, a2), helper))))
    # normalise((1 + d, a x b)), inlined: this is the live path's most frequent call.
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n > _EPS:
        return (w / n, x / n, y / n, z / n)
    return IDENTITY


def frame_rotation(
    from_axis: Vector, from_normal: Vector, to_axis: Vector, to_normal: Vector
) -> Quaternion:
    """The rotation taking frame (axis, normal) onto (axis, normal): a swing of the axis,
    then a twist about it (as :func:`.quaternions.frame_rotation`)."""
    swing = from_two_vectors(from_axis, to_axis)
    n0, n1, n2 = rotate(swing, from_normal)  # the from-normal, swung
    a0, a1, a2 = unit(to_axis)
    m0, m1, m2 = to_normal
    sine = (n1 * m2 - n2 * m1) * a0 + (n2 * m0 - n0 * m2) * a1 + (n0 * m1 - n1 * m0) * a2
    cosine = n0 * m0 + n1 * m1 + n2 * m2
    return multiply(from_axis_angle((a0, a1, a2), math.atan2(sine, cosine)), swing)


def slerp(a: Quaternion, b: Quaternion, t: float) -> Quaternion:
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
    return normalise(tuple(wa * p + wb * q for p, q in zip(a, b, strict=True)))


def yaw_only(q: Quaternion) -> Quaternion:
    """The rotation about +Z alone that turns -Y the way ``q`` does."""
    forward = rotate(q, (0.0, -1.0, 0.0))
    return from_axis_angle((0.0, 0.0, 1.0), math.atan2(forward[0], -forward[1]))


def smoothstep(x: float) -> float:
    """``3x^2 - 2x^3`` of ``x`` clipped to [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


# ----------------------------------------------------------------------------------------
# Two-bone IK (see :mod:`.ik`, whose numpy functions these follow line by line).


def soft_reach(distance: float, total: float, softness: float) -> float:
    """Reached distance for a target at ``distance`` of a limb of length ``total``."""
    if softness <= 0:
        return min(distance, total * (1.0 - 1e-9))
    start = (1.0 - softness) * total
    if not distance > start:
        return distance
    width = softness * total
    return start + width * (1.0 - math.exp(-(distance - start) / width))


def two_bone_ik(
    root: Vector, target: Vector, upper: float, lower: float, bend_direction: Vector, softness
):
    """One limb of :func:`.ik.two_bone_ik`: (root, middle, end, normal, reached)."""
    delta = sub(target, root)
    distance = norm(delta)
    if distance > 1e-9:
        axis = (delta[0] / distance, delta[1] / distance, delta[2] / distance)
    else:
        axis = (0.0, 0.0, -1.0)
    total = upper + lower
    shortest = abs(upper - lower) + 1e-6 * total
    reach = max(soft_reach(distance, total, softness), shortest)
    reached = abs(reach - distance) < 1e-9
    upper_sq = upper * upper
    along = (upper_sq + reach * reach - lower * lower) / (2.0 * reach)
    height = math.sqrt(max(upper_sq - along * along, 0.0))
    along_axis = dot(bend_direction, axis)
    bend = (
        bend_direction[0] - along_axis * axis[0],
        bend_direction[1] - along_axis * axis[1],
        bend_direction[2] - along_axis * axis[2],
    )
    bend_norm = norm(bend)
    if bend_norm > 1e-9:
        bend = (bend[0] / bend_norm, bend[1] / bend_norm, bend[2] / bend_norm)
    else:
        helper = (0.0, 0.0, 1.0) if abs(axis[2]) < 0.9 else (1.0, 0.0, 0.0)
        bend = unit(cross(axis, helper))
    middle = (
        root[0] + axis[0] * along + bend[0] * height,
        root[1] + axis[1] * along + bend[1] * height,
        root[2] + axis[2] * along + bend[2] * height,
    )
    end = (root[0] + axis[0] * reach, root[1] + axis[1] * reach, root[2] + axis[2] * reach)
    return root, middle, end, cross(bend, axis), reached


def limb_rotations(
    root: Vector, middle: Vector, end: Vector, normal: Vector, rest_bones, rest_normal: Vector
) -> tuple[Quaternion, Quaternion]:
    """Upper and lower bone rotations of one solved limb, as :func:`.ik.limb_rotations`
    (``rest_bones``: the unit rest upper and lower bone directions)."""
    normal = unit(normal)
    upper = frame_rotation(rest_bones[0], rest_normal, unit(sub(middle, root)), normal)
    lower = frame_rotation(rest_bones[1], rest_normal, unit(sub(end, middle)), normal)
    return upper, lower


def swing_bend_direction(axis_local: Vector, reference_axis: Vector, reference_bend: Vector):
    """:func:`.ik.swing_bend_direction` with a unit ``reference_axis``."""
    return rotate(from_two_vectors(reference_axis, axis_local), reference_bend)


def pole(root: Vector, middle: Vector, end: Vector) -> Vector:
    """A pole point out from the middle joint in the limb's plane (see the solver)."""
    reach = sub(end, root)
    length = norm(reach)
    safe = max(length, 1e-12)
    axis = (reach[0] / safe, reach[1] / safe, reach[2] / safe)
    offset = sub(middle, root)
    along = dot(offset, axis)
    perpendicular = (
        offset[0] - along * axis[0],
        offset[1] - along * axis[1],
        offset[2] - along * axis[2],
    )
    return add(middle, scale(unit(perpendicular), length + 0.1))
