"""Rotation utilities: algebra against matrices, round trips, edge cases."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lucy_live.common import rotation_arrays as quat

finite = st.floats(-10, 10, allow_nan=False)
quats = arrays(float, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 0.1)
vectors = arrays(float, 3, elements=finite)


@settings(max_examples=60, deadline=None)
@given(quats, quats, vectors)
def test_multiply_and_rotate_match_matrices(a, b, v):
    a, b = quat.normalise(a), quat.normalise(b)
    np.testing.assert_allclose(
        quat.to_matrix(quat.multiply(a, b)), quat.to_matrix(a) @ quat.to_matrix(b), atol=1e-9
    )
    np.testing.assert_allclose(quat.rotate(a, v), quat.to_matrix(a) @ v, atol=1e-9)
    np.testing.assert_allclose(quat.rotate_inverse(a, quat.rotate(a, v)), v, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(quats)
def test_matrix_and_rotation_vector_round_trips(q):
    q = quat.normalise(q)
    # q and -q are the same rotation (and half turns have w = 0): compare up to sign.
    again = quat.from_matrix(quat.to_matrix(q))
    np.testing.assert_allclose(abs(np.dot(again, q)), 1.0, atol=1e-9)
    back = quat.from_rotation_vector(quat.to_rotation_vector(q))
    np.testing.assert_allclose(abs(np.dot(back, q)), 1.0, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(vectors, vectors)
def test_from_two_vectors_turns_a_onto_b(a, b):
    if np.linalg.norm(a) < 1e-3 or np.linalg.norm(b) < 1e-3:
        return
    q = quat.from_two_vectors(a, b)
    np.testing.assert_allclose(quat.rotate(q, quat.unit(a)), quat.unit(b), atol=1e-7)


def test_from_two_vectors_opposite_is_a_half_turn():
    a = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    q = quat.from_two_vectors(a, -a)
    np.testing.assert_allclose(quat.rotate(q, a), -a, atol=1e-12)
    np.testing.assert_allclose(quat.angle(q), np.pi)


def test_slerp_end_points_midpoint_and_shortest_path():
    a = quat.from_axis_angle([0, 0, 1.0], 0.2)
    b = quat.from_axis_angle([0, 0, 1.0], 1.0)
    np.testing.assert_allclose(quat.slerp(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(quat.slerp(a, -b, 1.0), b, atol=1e-12)  # sign does not matter
    np.testing.assert_allclose(quat.slerp(a, b, 0.5), quat.from_axis_angle([0, 0, 1.0], 0.6))
    np.testing.assert_allclose(quat.slerp(a, a, np.array([0.3, 0.7])), [a, a], atol=1e-12)


def test_yaw_of_a_figure_facing_minus_y():
    turned_left = quat.from_axis_angle([0, 0, 1.0], 0.5)
    tilted = quat.multiply(turned_left, quat.from_axis_angle([1.0, 0, 0], 0.3))
    assert quat.yaw_of(turned_left) == np.float64(0.5) or np.isclose(quat.yaw_of(turned_left), 0.5)
    np.testing.assert_allclose(quat.yaw_of(tilted), 0.5, atol=1e-12)
    np.testing.assert_allclose(quat.yaw_only(tilted), turned_left, atol=1e-12)


def test_vectorised_over_leading_axes_and_zero_inputs():
    q = quat.normalise(np.random.default_rng(0).normal(size=(5, 3, 4)))
    v = np.ones((5, 3, 3))
    assert quat.rotate(q, v).shape == (5, 3, 3)
    assert quat.multiply(q, q[:, :1]).shape == (5, 3, 4)
    np.testing.assert_array_equal(quat.normalise(np.zeros(4)), quat.IDENTITY)
    np.testing.assert_array_equal(quat.from_axis_angle(np.zeros(3), 1.0), quat.IDENTITY)
    np.testing.assert_array_equal(quat.unit(np.zeros(3)), np.zeros(3))


def test_from_two_vectors_nearly_opposite_keeps_its_axis():
    # found by hypothesis: 3e-5 rad short of opposite was once treated as opposite
    a = np.array([0.0, 1.0, 0.0])
    b = np.array([6.10351562e-05, -2.0, 0.0])
    q = quat.from_two_vectors(a, b)
    np.testing.assert_allclose(quat.rotate(q, a), quat.unit(b), atol=1e-12)
