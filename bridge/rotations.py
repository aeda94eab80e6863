"""Small rotation helpers on plain floats (one record at a time, no numpy overhead).

Quaternions are (w, x, y, z), unit length, and rotate vectors from a sensor frame into the
frame named by the caller. Euler angles follow the tracker convention shared by Polhemus
and Ascension: azimuth about Z, then elevation about Y, then roll about X (intrinsic
Z-Y'-X''), in degrees; the rotation matrix is ``Rz(azimuth) @ Ry(elevation) @ Rx(roll)``.
"""

from __future__ import annotations

import math

Quaternion = tuple[float, float, float, float]
Vector = tuple[float, float, float]

IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)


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


def quat_conjugate(q: Quaternion) -> Quaternion:
    """Inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalise(q: Quaternion) -> Quaternion:
    """Unit quaternion with the sign chosen so that w >= 0 (one of the two equal forms)."""
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if norm == 0.0 or not math.isfinite(norm):
        raise ValueError(f"cannot normalise quaternion {q}: its length is {norm}")
    sign = 1.0 if q[0] >= 0.0 else -1.0
    return (sign * q[0] / norm, sign * q[1] / norm, sign * q[2] / norm, sign * q[3] / norm)


def quat_rotate(q: Quaternion, v: Vector) -> Vector:
    """Rotate vector ``v`` by unit quaternion ``q``."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * cross(q.xyz, v); v' = v + w t + cross(q.xyz, t): fewer multiplies than q v q*.
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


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
