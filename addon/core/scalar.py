"""Vector and two-bone IK helpers on Python floats, for one live frame.

The same mathematics as :mod:`.ik` on tuples instead of arrays: vectors ``(x, y, z)`` of
Python floats, metres. Quaternions come from the project's one float quaternion module,
:mod:`lucy_live.common.rotation_floats` ((w, x, y, z), its rule for degenerate input included).

Why a second implementation: a live frame (N = 1) pays numpy's per-call cost (about a
microsecond) on arrays of a few elements, while the same arithmetic on floats costs
tens of nanoseconds, so the live solver (:mod:`.solver.live`, whose docstring has the
measured difference) runs on these. Each function is the float twin of the numpy function
its docstring names and follows it operation by operation (same formulas, same guards), so
the two agree to rounding; ``tests/addon/core/test_float_twins.py`` pairs every function
here with its twin and checks them against each other, ``test_scalar.py`` more
thoroughly, and ``test_live_frame_equivalence.py`` the whole live path against a
vectorised take.
"""

from __future__ import annotations

import math

from ...common.rotation_floats import (
    Vector,
    quat_frame_rotation,
    quat_from_two_vectors,
    quat_rotate,
    vector_cross,
    vector_unit,
)
from .ik import UNSOFTEN_WIDTHS

# Vector arithmetic: numpy's operators (+, -, *, dot, norm) on one (x, y, z).


def add(a: Vector, b: Vector) -> Vector:
    """``np.add(a, b)``: ``a + b`` of two vectors."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vector, b: Vector) -> Vector:
    """``np.subtract(a, b)``: ``a - b`` of two vectors."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vector, s: float) -> Vector:
    """``np.multiply(a, s)``: a vector times a number."""
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a: Vector, b: Vector) -> float:
    """``np.dot(a, b)`` of two vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: Vector) -> float:
    """``np.linalg.norm(a)``: a vector's length."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def smoothstep(x: float) -> float:
    """Float twin of :func:`.feet.smoothstep`: ``3x^2 - 2x^3`` of ``x`` clipped to [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def strain_to_curl(raw, open_raw, span) -> list[float]:
    """Float twin of :func:`.fingers.strain_to_curl` for one frame: curls in [0, 1] of C
    raw strain readings, with each channel's open reading and ``span`` (closed minus
    open, given once by the plan). Zero spans and NaN readings give numpy's values
    (+-inf clipped to 0 or 1, NaN for 0 / 0 and NaN kept, as ``np.minimum``/``np.maximum``
    keep it)."""
    curl = []
    for reading, open_reading, width in zip(raw, open_raw, span, strict=True):
        if width == 0.0:  # numpy's division: +-inf, or NaN for 0 / 0
            if reading != open_reading:
                x = math.copysign(math.inf, reading - open_reading)
            else:
                x = math.nan
        else:
            x = (reading - open_reading) / width
        # A NaN stays NaN (max and min return a NaN first argument), as numpy's does.
        curl.append(min(max(x, 0.0), 1.0))
    return curl


# ----------------------------------------------------------------------------------------
# Two-bone IK: float twins of :mod:`.ik`'s numpy functions, line by line.


def soft_reach(distance: float, total: float, softness: float) -> float:
    """Float twin of :func:`.ik.soft_reach`: the reached distance (metres) for a target at
    ``distance`` of a limb of length ``total``."""
    if softness <= 0:
        return min(distance, total * (1.0 - 1e-9))
    start = (1.0 - softness) * total
    if not distance > start:
        return distance
    width = softness * total
    return start + width * (1.0 - math.exp(-(distance - start) / width))


def unsoftened_distance(distance: float, total: float, softness: float, weight: float) -> float:
    """Float twin of :func:`.ik.unsoftened_distance` (metres)."""
    if softness <= 0:
        return distance
    start = (1.0 - softness) * total
    if not distance > start:
        return distance
    width = softness * total
    cap = 1.0 - math.exp(-UNSOFTEN_WIDTHS)
    fraction = min(max((distance - start) / width, 0.0), cap)
    asked = start - width * math.log1p(-fraction)
    return distance + weight * (asked - distance)


def semi_axes_at(along: float, stations, radii) -> tuple[float, float]:
    """Float twin of :meth:`...common.body_volumes.BodyVolume.semi_axes` at one position
    ``along`` (metres): ``radii`` one (a, b) pair per increasing station, linear between
    stations and held beyond them (as ``numpy.interp``)."""
    if along <= stations[0]:
        return radii[0]
    for i in range(1, len(stations)):
        if along < stations[i]:
            t = (along - stations[i - 1]) / (stations[i] - stations[i - 1])
            (a0, b0), (a1, b1) = radii[i - 1], radii[i]
            return a0 + t * (a1 - a0), b0 + t * (b1 - b0)
    return radii[-1]


def push_out_of_volume(point: Vector, start, axis, length: float, basis, stations, radii) -> Vector:
    """Float twin of :meth:`...common.body_volumes.BodyVolume.push_out` for one point
    (metres, the volume's frame): the volume given by its fields (``basis`` two rows,
    ``radii`` one (a, b) pair per station)."""
    rel = sub(point, start)
    along = dot(rel, axis)
    if not 0.0 < along < length:
        return point
    a, b = dot(rel, basis[0]), dot(rel, basis[1])
    ra, rb = semi_axes_at(along, stations, radii)
    radial = math.hypot(a, b)
    rho = math.hypot(a / ra, b / rb)
    wall = radial / rho if rho > 1e-9 else min(ra, rb)
    if not radial < wall:
        return point
    if radial < 1e-9:
        ua, ub, wall = 1.0, 0.0, ra
    else:
        ua, ub = a / radial, b / radial
    k = wall - radial
    return (
        point[0] + k * (ua * basis[0][0] + ub * basis[1][0]),
        point[1] + k * (ua * basis[0][1] + ub * basis[1][1]),
        point[2] + k * (ua * basis[0][2] + ub * basis[1][2]),
    )


def two_bone_ik(
    root: Vector, target: Vector, upper: float, lower: float, bend_direction: Vector, softness
):
    """Float twin of :func:`.ik.two_bone_ik` for one limb: (root, middle, end, normal,
    reached), the :class:`~.ik.TwoBoneSolution` fields as a tuple (metres)."""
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
        bend = vector_unit(vector_cross(axis, helper))
    middle = (
        root[0] + axis[0] * along + bend[0] * height,
        root[1] + axis[1] * along + bend[1] * height,
        root[2] + axis[2] * along + bend[2] * height,
    )
    end = (root[0] + axis[0] * reach, root[1] + axis[1] * reach, root[2] + axis[2] * reach)
    return root, middle, end, vector_cross(bend, axis), reached


def limb_rotations(
    root: Vector, middle: Vector, end: Vector, normal: Vector, rest_bones, rest_normal: Vector
) -> tuple[tuple, tuple]:
    """Float twin of :func:`.ik.limb_rotations` for one limb: the upper and lower bones'
    world delta rotations (w, x, y, z) (``rest_bones``: the unit rest upper and lower bone
    directions, ``rest_normal`` the unit rest bend normal)."""
    normal = vector_unit(normal)
    upper = quat_frame_rotation(rest_bones[0], rest_normal, vector_unit(sub(middle, root)), normal)
    lower = quat_frame_rotation(rest_bones[1], rest_normal, vector_unit(sub(end, middle)), normal)
    return upper, lower


def swing_bend_direction(axis_local: Vector, reference_axis: Vector, reference_bend: Vector):
    """Float twin of :func:`.ik.swing_bend_direction` with a unit ``reference_axis`` and
    its ``reference_bend`` (:func:`.ik.reference_bend_direction`) given."""
    return quat_rotate(quat_from_two_vectors(reference_axis, axis_local), reference_bend)


def pole(root: Vector, middle: Vector, end: Vector) -> Vector:
    """Float twin of :func:`.solver.batch.poles` for one limb: a pole point (metres) out
    from the middle joint in the limb's plane."""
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
    return add(middle, scale(vector_unit(perpendicular), length + 0.1))
