"""The Python-float helpers of the live path agree with their numpy twins.

:mod:`lucy_live.common.rotation_floats` (the one float quaternion module) repeats
:mod:`lucy_live.common.rotation_arrays`, and :mod:`lucy_live.addon.core.scalar` repeats
:mod:`.ik`, on tuples of floats (one live frame); the state-sharing one-frame steps (One
Euro, hold, foot planter, table evaluation) repeat their vectorised methods. Each pair is
checked here on random and degenerate inputs; the whole live solver is checked in
``test_live_frame_equivalence.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core import ik, scalar
from lucy_live.addon.core.feet import FootPlanter
from lucy_live.addon.core.filters import OneEuroFilter, OneEuroParams
from lucy_live.addon.core.sensors import HoldLastValid
from lucy_live.addon.core.tables import TABLE_NAMES, CorrespondenceTables, Row
from lucy_live.common import rotation_arrays as quat
from lucy_live.common import rotation_floats as rot
from lucy_live.common.body import SensorSamples

RNG = np.random.default_rng(11)


def _quats(n):
    return quat.normalise(RNG.normal(size=(n, 4)))


def _vectors(n):
    return RNG.normal(size=(n, 3))


def close(a, b, atol=1e-12):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=0, atol=atol)


def test_rotations_and_products_agree():
    q, r, v = _quats(50), _quats(50), _vectors(50)
    for i in range(50):
        qi, ri, vi = tuple(q[i]), tuple(r[i]), tuple(v[i])
        close(rot.quat_rotate(qi, vi), quat.rotate(q[i], v[i]))
        close(rot.quat_rotate_inverse(qi, vi), quat.rotate_inverse(q[i], v[i]))
        close(rot.quat_multiply(qi, ri), quat.multiply(q[i], r[i]))
        close(rot.quat_slerp(qi, ri, 0.3), quat.slerp(q[i], r[i], 0.3))
        close(rot.quat_yaw_only(qi), quat.yaw_only(q[i]))
        close(rot.quat_from_axis_angle(vi, 0.7), quat.from_axis_angle(v[i], 0.7))
        close(rot.vector_unit(vi), quat.unit(v[i]))
        close(rot.vector_cross(vi, tuple(v[i - 1])), quat.cross(v[i], v[i - 1]))


def test_two_vector_and_frame_rotations_agree_including_opposite_directions():
    a, b = _vectors(40), _vectors(40)
    b[:5] = -a[:5]  # opposite: the deterministic half turn
    b[5:8] = a[5:8] * 2.0  # parallel
    a[8, 0] = 5.0
    b[8] = -a[8]  # opposite, nearly along X: the other helper axis
    for i in range(40):
        close(
            rot.quat_from_two_vectors(tuple(a[i]), tuple(b[i])), quat.from_two_vectors(a[i], b[i])
        )
    na = quat.unit(np.cross(a, _vectors(40)))
    nb = quat.unit(np.cross(b, _vectors(40)))
    for i in range(40):
        close(
            rot.quat_frame_rotation(tuple(a[i]), tuple(na[i]), tuple(b[i]), tuple(nb[i])),
            quat.frame_rotation(a[i], na[i], b[i], nb[i]),
        )
    close(rot.quat_from_axis_angle((0.0, 0.0, 0.0), 1.0), quat.from_axis_angle(np.zeros(3), 1.0))


def test_one_rule_for_degenerate_quaternions_in_both_modules():
    """Zero, subnormal, NaN and infinite lengths give the identity, floats and arrays alike;
    only quat_has_direction tells a caller that must reject such a reading."""
    degenerate = [(0.0, 0.0, 0.0, 0.0), (1e-14, 0.0, 0.0, 0.0), (np.nan, 0.0, 0.0, 1.0)]
    degenerate.append((np.inf, 0.0, 0.0, 0.0))
    for q in degenerate:
        assert rot.quat_normalise(q) == rot.IDENTITY
        assert not rot.quat_has_direction(q)
        if np.all(np.isfinite(q)):
            close(quat.normalise(np.array(q)), rot.IDENTITY)
    q = (-2.0, 0.0, 0.0, 0.0)  # normalising keeps the sign
    assert rot.quat_has_direction(q) and rot.quat_normalise(q) == (-1.0, 0.0, 0.0, 0.0)
    assert rot.quat_positive_w(rot.quat_normalise(q)) == (1.0, -0.0, -0.0, -0.0)


@pytest.mark.parametrize("softness", [0.0, 0.02])
def test_two_bone_ik_and_limb_rotations_agree(softness):
    roots = _vectors(30) * 0.1
    targets = roots + _vectors(30) * 0.3
    targets[0] = roots[0]  # target at the root
    targets[1] = roots[1] + [0.0, 0.0, -0.9]  # beyond reach
    bends = _vectors(30)
    bends[2] = targets[2] - roots[2]  # bend along the axis: no bend plane
    rest = ik.rest_limb(
        np.array([0.0, 0, 0]), np.array([0.0, 0, -0.3]), np.array([0.0, 0, -0.55]), [1.0, 0, 0]
    )
    for i in range(30):
        solution = ik.two_bone_ik(roots[i], targets[i], 0.3, 0.25, bends[i], softness)
        one = scalar.two_bone_ik(
            tuple(roots[i]), tuple(targets[i]), 0.3, 0.25, tuple(bends[i]), softness
        )
        close(one[1], solution.middle)
        close(one[2], solution.end)
        close(one[3], solution.normal)
        assert one[4] == bool(solution.reached)
        upper, lower = ik.limb_rotations(solution, rest)
        got = scalar.limb_rotations(*one[:4], rest.bones.tolist(), tuple(rest.normal[0]))
        close(got[0], upper)
        close(got[1], lower)


def test_one_euro_step_continues_a_batch_and_a_batch_continues_steps():
    params = OneEuroParams(min_cutoff_hz=0.8, beta=3.0)
    values = RNG.normal(size=(40, 6, 3)).cumsum(axis=0) * 0.01
    times = np.arange(40) / 60.0
    times[20] = times[19]  # a repeated stamp
    whole = OneEuroFilter(params)(values, times)
    mixed = OneEuroFilter(params)
    out = [mixed(values[:10], times[:10])]
    out += [np.array([mixed.step(values[i].tolist(), times[i], (6, 3))]) for i in range(10, 30)]
    out.append(mixed(values[30:], times[30:]))
    close(np.concatenate(out), whole)


def test_hold_step_equals_the_vectorised_hold():
    n = 30
    positions = RNG.normal(size=(n, 7, 3))
    orientations = RNG.normal(size=(n, 7, 4))
    valid = RNG.random((n, 7)) > 0.3
    positions[3, 2] = np.nan
    orientations[4, 1] = 0.0
    valid[3, 2] = valid[4, 1] = True  # so those count as non-finite and as no direction
    frames = SensorSamples(np.arange(n) / 60.0, positions, orientations, valid, np.zeros((n, 9)))
    fallback = RNG.normal(size=(7, 3))
    vectorised = HoldLastValid(fallback)
    stepped = HoldLastValid(fallback)
    for i in range(n):
        frame = SensorSamples(
            frames.times_s[i : i + 1],
            positions[i : i + 1],
            orientations[i : i + 1],
            valid[i : i + 1],
            np.zeros((1, 9)),
        )
        want_p, want_q = vectorised(frame)
        got_p, got_q = stepped.step(frame)
        close(got_p, want_p[0])
        close(got_q, want_q[0])
    assert stepped.replaced == vectorised.replaced
    assert stepped.replaced == {
        "flagged": int(np.count_nonzero(~valid)),
        "non_finite": 1,
        "no_direction": 1,
    }
    whole = HoldLastValid(fallback)
    whole(frames)
    assert whole.replaced == stepped.replaced  # a whole take counts the same


def test_planter_step_equals_the_vectorised_planter():
    n = 60
    free = RNG.normal(size=(n, 2, 2)).cumsum(axis=0) * 0.01
    contact = (np.arange(n)[:, None] // np.array([7, 11])) % 2 == 0
    times = np.arange(n) / 60.0
    whole = FootPlanter(2, 0.2)(free, contact, times)
    stepped = FootPlanter(2, 0.2)
    got = [stepped.step(free[i].tolist(), contact[i].tolist(), times[i]) for i in range(n)]
    close(got, whole)


def test_table_evaluation_on_floats_equals_the_vectorised_one():
    tables = {name: [] for name in TABLE_NAMES}
    tables["hand.L.x"] = [Row("hanging", -0.2, -0.1), Row("spread", 1.0, 1.2)]
    tables["hand.R.y"] = [Row("forward", 0.5, 0.4)]
    tables["foot.L.z"] = [
        Row("stand", -1.0, -1.0),
        Row("knee_up", -0.4, -0.5),
        Row("forward", 0.2, 0.1),
    ]
    compiled = CorrespondenceTables(tables)
    values = RNG.normal(size=(200, 5, 3)) * 1.5
    values[0, 2, 2] = -0.4  # exactly on a row
    want = compiled.evaluate(values)
    for i in range(200):
        close(compiled.evaluate_one(values[i].reshape(15).tolist()), want[i].reshape(15))
