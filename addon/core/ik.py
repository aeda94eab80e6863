"""Analytic two-bone inverse kinematics (arms and legs), vectorised over frames and limbs.

The paper's inverse transformation: from the target (wrist or ankle) and the two segment
lengths, the root joint's rotation (2 DOF) and the middle joint's bend (1 DOF) follow in
closed form; the remaining freedom, the middle joint's position around the root-target
axis, is given by a *bend direction*. :func:`swing_bend_direction` supplies a plausible
one (elbows down and back, knees forward) that is continuous from frame to frame.

Targets within ``(1 - softness)`` of full reach are met exactly. Beyond, the limb points
straight at the target and its extension approaches full length smoothly (an exponential
ease, continuous in value and slope), so there is no snap and never a NaN.

Units: metres. Arrays broadcast over leading axes, e.g. (N, 4, 3) for four limbs of N
frames with per-limb lengths of shape (4,).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...common import rotation_arrays as quat

DEFAULT_SOFTNESS = 0.02
"""Fraction of full reach over which extension is softened."""


def _sum_last(x: np.ndarray) -> np.ndarray:
    """``np.sum(x, axis=-1, keepdims=True)`` without its Python wrapper (per-call cost)."""
    return np.add.reduce(x, -1, keepdims=True)


@dataclass(frozen=True)
class TwoBoneSolution:
    """Joint positions of a solved limb (metres) and its bend-plane normal."""

    root: np.ndarray  # (..., 3)
    middle: np.ndarray  # (..., 3) elbow or knee
    end: np.ndarray  # (..., 3) reached wrist or ankle (the target when reachable)
    normal: np.ndarray  # (..., 3) unit bend-plane normal, cross(bend, axis)
    reached: np.ndarray  # (...,) bool: the target was met exactly


def soft_reach(distance: np.ndarray, total: np.ndarray, softness: float) -> np.ndarray:
    """Reached distance for a target at ``distance`` of a limb of length ``total``.

    The identity up to ``(1 - softness) * total``, then an exponential ease that tends to
    (never reaches) ``total``; C1-continuous. Metres.
    """
    distance = np.asarray(distance, dtype=float)
    total = np.asarray(total, dtype=float)
    if softness <= 0:
        return np.minimum(distance, total * (1.0 - 1e-9))
    start = (1.0 - softness) * total
    width = softness * total
    eased = start + width * (1.0 - np.exp(-(distance - start) / width))
    return np.where(distance > start, eased, distance)


UNSOFTEN_WIDTHS = 3.0
"""How far into the soft ease :func:`unsoftened_distance` asks at most, in widths of the
ease (``softness x total``): the limb then reaches 99.9% of its length (softness 0.02),
and a target beyond that is left to the ease."""


def unsoftened_distance(
    distance: np.ndarray, total: np.ndarray, softness: float, weight: np.ndarray
) -> np.ndarray:
    """The distance (metres) to ask :func:`two_bone_ik` for so that the soft ease reaches
    ``distance`` (the inverse of :func:`soft_reach`), blended in by ``weight`` in [0, 1]
    (0: ``distance`` as it is). Asked at most :data:`UNSOFTEN_WIDTHS` widths into the
    ease, so a target near or past full reach stays soft. Continuous in ``distance`` and
    ``weight``. Why: the ease pulls the end short by up to 0.7% of the limb, along the
    root-to-target line, so a planted foot under a passing hip slides by the change of
    that shortfall (a straight-legged walk, 1 mm per frame)."""
    distance = np.asarray(distance, dtype=float)
    total = np.asarray(total, dtype=float)
    if softness <= 0:
        return distance
    start = (1.0 - softness) * total
    width = softness * total
    cap = 1.0 - np.exp(-UNSOFTEN_WIDTHS)
    fraction = np.clip((distance - start) / width, 0.0, cap)
    asked = np.where(distance > start, start - width * np.log1p(-fraction), distance)
    return distance + np.asarray(weight, dtype=float) * (asked - distance)


def _any_perpendicular(axis: np.ndarray) -> np.ndarray:
    helper = np.where(
        np.abs(axis[..., 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    )
    return quat.unit(quat.cross(axis, helper))


def two_bone_ik(
    root: np.ndarray,
    target: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    bend_direction: np.ndarray,
    softness: float = DEFAULT_SOFTNESS,
) -> TwoBoneSolution:
    """Solve a two-bone limb from ``root`` towards ``target`` (..., 3), metres.

    ``upper`` / ``lower``: segment lengths (broadcast against the leading axes);
    ``bend_direction`` (..., 3): where the middle joint should point, any vector not
    parallel to the root-target axis (its component along the axis is ignored).
    """
    root = np.asarray(root, dtype=float)
    target = np.asarray(target, dtype=float)
    upper = np.asarray(upper, dtype=float)[..., None]
    lower = np.asarray(lower, dtype=float)[..., None]
    delta = target - root
    distance = np.sqrt(_sum_last(delta * delta))
    # The selects only matter for degenerate limbs; skipping them when none is keeps a
    # live frame (a few dozen tiny numpy calls) fast, and gives the same numbers.
    if (distance > 1e-9).all():
        axis = delta / distance
    else:
        axis = np.where(distance > 1e-9, delta / np.maximum(distance, 1e-9), [0.0, 0.0, -1.0])
    total = upper + lower
    shortest = np.abs(upper - lower) + 1e-6 * total
    reach = np.maximum(soft_reach(distance, total, softness), shortest)
    reached = np.abs(reach - distance)[..., 0] < 1e-9
    upper_sq = upper * upper
    along = (upper_sq + reach * reach - lower * lower) / (2.0 * reach)
    height = np.sqrt(np.maximum(upper_sq - along * along, 0.0))
    bend = bend_direction - _sum_last(bend_direction * axis) * axis
    bend_norm = np.sqrt(_sum_last(bend * bend))
    if (bend_norm > 1e-9).all():
        bend = bend / bend_norm
    else:
        bend = np.where(
            bend_norm > 1e-9, bend / np.maximum(bend_norm, 1e-9), _any_perpendicular(axis)
        )
    middle = root + axis * along + bend * height
    end = root + axis * reach
    # The same sense as cross(upper bone, lower bone), the rest limbs' bend normal.
    normal = quat.cross(bend, axis)
    return TwoBoneSolution(root, middle, end, normal, reached)


def swing_bend_direction(
    axis_local: np.ndarray,
    reference_axis: np.ndarray,
    hanging_bend: np.ndarray,
    reference_bend: np.ndarray | None = None,
) -> np.ndarray:
    """A continuous bend direction for a limb pointing along ``axis_local`` (..., 3).

    The direction the middle joint takes when the limb hangs straight down is
    ``hanging_bend``; for any other limb direction it is carried along by the smallest
    rotation from ``reference_axis``. This is continuous everywhere except at
    ``-reference_axis``, which is chosen where the limb cannot go (for the left arm: into
    the body, behind the back). All vectors in the body's (chest or pelvis) frame.
    ``reference_bend`` (from :func:`reference_bend_direction`) saves recomputing the
    constant part.
    """
    reference_axis = quat.unit(np.asarray(reference_axis, dtype=float))
    if reference_bend is None:
        reference_bend = reference_bend_direction(reference_axis, hanging_bend)
    swing = quat.from_two_vectors(np.broadcast_to(reference_axis, np.shape(axis_local)), axis_local)
    return quat.rotate(swing, reference_bend)


def reference_bend_direction(reference_axis: np.ndarray, hanging_bend: np.ndarray) -> np.ndarray:
    """The bend direction at ``reference_axis`` used by :func:`swing_bend_direction`."""
    down = np.array([0.0, 0.0, -1.0])
    reference_axis = quat.unit(np.asarray(reference_axis, dtype=float))
    return quat.rotate(quat.from_two_vectors(down, reference_axis), hanging_bend)


@dataclass(frozen=True)
class RestLimb:
    """A limb's rest pose prepared for :func:`limb_rotations`: unit rest bone directions
    (..., 2, 3) (upper, lower) and the unit rest bend normal (..., 1, 3), shared by both
    bones. Prepare it once per rig (:func:`rest_limb`): a live frame should not redo it."""

    bones: np.ndarray
    normal: np.ndarray


def rest_limb(
    rest_root: np.ndarray, rest_middle: np.ndarray, rest_end: np.ndarray, rest_normal: np.ndarray
) -> RestLimb:
    """The :class:`RestLimb` of rest joint positions (..., 3) metres and bend normal."""
    rest_bones = np.stack(
        np.broadcast_arrays(rest_middle - rest_root, rest_end - rest_middle), axis=-2
    )
    return RestLimb(quat.unit(rest_bones), quat.unit(np.asarray(rest_normal, float))[..., None, :])


def limb_rotations(
    solution: TwoBoneSolution,
    rest_root: np.ndarray | RestLimb,
    rest_middle: np.ndarray | None = None,
    rest_end: np.ndarray | None = None,
    rest_normal: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World delta rotations (w, x, y, z) of the upper and lower bones taking the rest
    limb (positions (..., 3), bend normal, or a prepared :class:`RestLimb`) onto the
    solved one; bone roll follows the bend plane, as Blender's IK does."""
    rest = (
        rest_root
        if isinstance(rest_root, RestLimb)
        else rest_limb(rest_root, rest_middle, rest_end, rest_normal)
    )
    # Both bones in one call (a live frame pays per numpy call, not per element); the
    # normal (..., 1, 3) broadcasts over the two bones.
    normal = quat.unit(solution.normal)[..., None, :]
    bones = np.stack((solution.middle, solution.end), axis=-2) - np.stack(
        (solution.root, solution.middle), axis=-2
    )
    both = quat.frame_rotation(rest.bones, rest.normal, quat.unit(bones), normal)
    return both[..., 0, :], both[..., 1, :]
