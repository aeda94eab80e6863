"""Analytic two-bone IK: exact when reachable, soft beyond, continuous bend directions."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.addon.core.ik import (
    UNSOFTEN_WIDTHS,
    limb_rotations,
    soft_reach,
    swing_bend_direction,
    two_bone_ik,
    unsoftened_distance,
)
from lucy_live.addon.core.retarget import (
    ELBOW_DOWN_BIAS,
    ELBOW_REFERENCE_AXIS,
    ELBOW_WHEN_HANGING,
    KNEE_REFERENCE_AXIS,
    KNEE_WHEN_HANGING,
)
from lucy_live.common import rotation_arrays as quat

lengths = st.floats(0.1, 0.5)


@settings(max_examples=80, deadline=None)
@given(
    lengths,
    lengths,
    st.floats(0.0, 0.97),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
)
def test_reachable_targets_are_met_exactly(upper, lower, fraction, direction, bend):
    direction = np.array(direction)
    bend = np.array(bend)
    if np.linalg.norm(direction) < 0.1 or np.linalg.norm(np.cross(direction, bend)) < 0.05:
        return
    shortest = abs(upper - lower)
    distance = shortest + 0.01 + fraction * (0.98 * (upper + lower) - shortest - 0.01)
    root = np.array([0.1, -0.2, 0.9])
    target = root + quat.unit(direction) * distance
    sol = two_bone_ik(root, target, upper, lower, bend)
    np.testing.assert_allclose(sol.end, target, atol=1e-9)
    assert sol.reached
    np.testing.assert_allclose(np.linalg.norm(sol.middle - root), upper, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(sol.end - sol.middle), lower, rtol=1e-9)
    # The middle joint lies on the bend direction's side of the axis.
    axis = quat.unit(target - root)
    side = bend - np.dot(bend, axis) * axis
    assert np.dot(sol.middle - root, side) > 0


def test_out_of_reach_points_straight_with_a_soft_continuous_extension():
    root = np.zeros(3)
    distances = np.linspace(0.0, 3.0, 3001)
    targets = np.stack([distances * 0.6, -distances * 0.8, 0 * distances], -1)
    sol = two_bone_ik(root, targets, 0.3, 0.25, np.array([0.0, 0.0, 1.0]))
    assert np.isfinite(sol.middle).all() and np.isfinite(sol.end).all()
    reach = np.linalg.norm(sol.end, axis=-1)
    assert np.all(reach <= 0.55 + 1e-12)
    assert np.all(np.diff(reach) >= -1e-12)  # monotone
    assert np.abs(np.diff(reach)).max() < 0.0011  # no jump (step is 1 mm)
    far = distances > 0.6
    np.testing.assert_allclose(quat.unit(sol.end[far]), [[0.6, -0.8, 0.0]] * far.sum(), atol=1e-9)
    # Exact until the soft zone, then within the last 2 %.
    exact = distances < 0.98 * 0.55
    np.testing.assert_allclose(
        reach[exact & (distances > 0.06)], distances[exact & (distances > 0.06)]
    )
    assert reach[-1] > 0.995 * 0.55
    # The soft curve is C1 at its start.
    start = 0.98 * 0.55
    eps = 1e-6
    slope = (soft_reach(start + eps, 0.55, 0.02) - soft_reach(start, 0.55, 0.02)) / eps
    np.testing.assert_allclose(slope, 1.0, atol=1e-4)


def test_an_unsoftened_target_lands_the_soft_limb_on_the_wanted_distance():
    """A foot on the floor asks the soft IK past its target so the ease lands it there
    (up to UNSOFTEN_WIDTHS into the ease); weight 0 asks for the target itself."""
    total, softness = 0.55, 0.02
    start, width = (1 - softness) * total, softness * total
    wanted = np.linspace(0.3, total * 1.01, 400)
    asked = unsoftened_distance(wanted, total, softness, 1.0)
    landed = soft_reach(asked, total, softness)
    reachable = wanted < start + width * (1 - np.exp(-UNSOFTEN_WIDTHS))
    np.testing.assert_allclose(landed[reachable], wanted[reachable], atol=1e-12)
    assert np.all(landed[~reachable] < wanted[~reachable])  # past the cap: left soft
    np.testing.assert_array_equal(unsoftened_distance(wanted, total, softness, 0.0), wanted)
    # Continuous in the distance (no jump at the ease's start or at the cap) and the weight.
    assert np.abs(np.diff(asked)).max() < 10 * (wanted[1] - wanted[0])
    half = unsoftened_distance(wanted, total, softness, 0.5)
    np.testing.assert_allclose(half, 0.5 * (asked + wanted))
    # A straight planted leg: without it the ease leaves the foot 0.7% of the leg short.
    assert total - soft_reach(total, total, softness) > 0.007 * total
    assert (
        abs(
            soft_reach(unsoftened_distance(0.999 * total, total, softness, 1.0), total, softness)
            - 0.999 * total
        )
        < 1e-12
    )


def test_degenerate_inputs_give_no_nan():
    root = np.zeros((4, 3))
    targets = np.array([[0, 0, 0], [0, 0, -0.01], [0, 0, -5.0], [0, 0, -0.3]], float)
    bends = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, 0.0], [0, 0, 1.0]])  # parallel
    sol = two_bone_ik(root, targets, 0.3, 0.2, bends)
    for array in (sol.middle, sol.end, sol.normal):
        assert np.isfinite(array).all()


def _elbow(directions):
    bend = swing_bend_direction(directions, ELBOW_REFERENCE_AXIS, ELBOW_WHEN_HANGING)
    bend = bend + np.array([0.0, 0.0, -ELBOW_DOWN_BIAS])
    bend = bend - np.sum(bend * directions, -1, keepdims=True) * directions
    return bend


def test_elbow_direction_is_plausible_and_never_vanishes_where_arms_go():
    named = {
        "hanging": ([0, 0, -1], lambda b: b[1] > 0.8),  # back
        "spread": ([1, 0, 0], lambda b: b[2] < -0.5),  # down
        "forward": ([0, -1, 0], lambda b: b[2] < -0.5 and b[0] > 0.3),  # down and out
        "overhead": ([0, 0, 1], lambda b: b[0] > 0.5),  # out
    }
    for name, (direction, plausible) in named.items():
        d = quat.unit(np.array(direction, float))
        assert plausible(quat.unit(_elbow(d))), name
    rng = np.random.default_rng(1)
    directions = quat.unit(rng.normal(size=(20000, 3)))
    away = directions @ -quat.unit(ELBOW_REFERENCE_AXIS) < np.cos(np.radians(30))
    assert np.linalg.norm(_elbow(directions[away]), axis=-1).min() > 0.3


def test_bend_directions_are_continuous_along_a_sweep():
    # Arm from hanging, out to the side, overhead, to the front, across the face, back down.
    keys = quat.unit(
        np.array([[0, 0, -1], [1, 0, 0], [0.1, 0, 1], [0, -1, 0], [-0.6, -0.6, 0.4], [0, 0, -1.0]])
    )
    path = np.concatenate(
        [
            quat.slerp(quat.IDENTITY, quat.from_two_vectors(a, b), np.linspace(0, 1, 400))
            for a, b in itertools.pairwise(keys)
        ]
    )
    starts = np.repeat(keys[:-1], 400, axis=0)
    directions = quat.rotate(path, starts)
    bends = quat.unit(_elbow(directions))
    jumps = np.degrees(np.arccos(np.clip(np.sum(bends[1:] * bends[:-1], -1), -1, 1)))
    assert jumps.max() < 3.0
    knees = swing_bend_direction(directions * [1, 1, -1], KNEE_REFERENCE_AXIS, KNEE_WHEN_HANGING)
    assert np.isfinite(knees).all()


def test_limb_rotations_carry_the_rest_bones_onto_the_solution():
    rest_root = np.array([0.12, 0.0, 0.85])
    rest_middle = np.array([0.13, 0.014, 0.62])
    rest_end = np.array([0.14, 0.0, 0.415])
    rest_normal = quat.unit(np.cross(rest_middle - rest_root, rest_end - rest_middle))
    upper = np.linalg.norm(rest_middle - rest_root)
    lower = np.linalg.norm(rest_end - rest_middle)
    sol = two_bone_ik(
        rest_root, np.array([0.4, -0.2, 0.9]), upper, lower, np.array([0.3, 0.5, -1.0])
    )
    d_upper, d_lower = limb_rotations(sol, rest_root, rest_middle, rest_end, rest_normal)
    np.testing.assert_allclose(
        sol.root + quat.rotate(d_upper, rest_middle - rest_root), sol.middle, atol=1e-12
    )
    np.testing.assert_allclose(
        sol.middle + quat.rotate(d_lower, rest_end - rest_middle), sol.end, atol=1e-12
    )
    # The rest limb solved towards its own end with its own bend gives no rotation.
    same = two_bone_ik(rest_root, rest_end, upper, lower, rest_middle - rest_root, softness=0.0)
    d0, d1 = limb_rotations(same, rest_root, rest_middle, rest_end, rest_normal)
    assert np.degrees(quat.angle(d0)) < 1e-6 and np.degrees(quat.angle(d1)) < 1e-6
