"""Feet: planting locks the place, release fades out, nothing sinks below the floor."""

from __future__ import annotations

import numpy as np

from lucy_live.addon.core.feet import FootPlanter, flatten_on_floor, keep_above_floor
from lucy_live.common import rotation_arrays as quat


def test_planted_foot_holds_its_place_and_releases_smoothly():
    times = np.arange(120) / 60
    free = np.zeros((120, 1, 2))
    free[:, 0, 0] = 0.2 * times  # the free target creeps forward
    contact = np.zeros((120, 1), bool)
    contact[20:70] = True
    out = FootPlanter(1, release_s=0.2)(free, contact, times)
    np.testing.assert_allclose(out[20:70, 0], np.broadcast_to(free[20, 0], (50, 2)))
    step = np.linalg.norm(np.diff(out[:, 0], axis=0), axis=-1)
    # No jump at the release instant: the first free frame moves like the free target.
    assert step[70 - 1] < 0.2 / 60 + 1e-9
    # Then the 17 cm held back are caught up smoothly (smoothstep over 0.2 s).
    held_back = free[70, 0, 0] - free[20, 0, 0]
    assert step.max() < 0.2 / 60 + 1.5 * held_back / (0.2 * 60) + 1e-9
    np.testing.assert_allclose(out[70 + 13 :, 0], free[70 + 13 :, 0], atol=1e-12)  # caught up


def test_planter_state_carries_across_calls():
    times = np.arange(90) / 60
    rng = np.random.default_rng(2)
    free = rng.normal(scale=0.01, size=(90, 2, 2)).cumsum(axis=0)
    contact = rng.uniform(size=(90, 2)) < 0.7
    whole = FootPlanter(2)(free, contact, times)
    live = FootPlanter(2)
    parts = [live(free[i : i + 1], contact[i : i + 1], times[i : i + 1]) for i in range(90)]
    np.testing.assert_allclose(np.concatenate(parts), whole, atol=1e-12)


def test_flat_on_the_floor_and_never_below():
    tilted = quat.multiply(
        quat.from_axis_angle([0, 0, 1.0], 0.4), quat.from_axis_angle([1.0, 0, 0], -0.5)
    )
    q = np.broadcast_to(tilted, (3, 4))
    flat = flatten_on_floor(q, np.array([0.0, 0.02, 0.2]), band=0.04)
    np.testing.assert_allclose(flat[0], quat.from_axis_angle([0, 0, 1.0], 0.4), atol=1e-12)
    np.testing.assert_allclose(flat[2], tilted, atol=1e-12)
    points = np.array([[[0, 0.03, -0.04], [0, -0.05, -0.04], [0, -0.12, -0.03]]])
    ankles = np.array([[[0.07, 0.0, 0.02]]])
    lifted = keep_above_floor(ankles, tilted[None, None], points)
    world = lifted[..., None, :] + quat.rotate(tilted, points)
    assert world[..., 2].min() > -1e-12
    assert world[..., 2].min() < 1e-12  # just touching


def test_replanting_during_a_release_does_not_jump():
    times = np.arange(60) / 60
    free = np.zeros((60, 1, 2))
    free[:, 0, 1] = np.linspace(0, 0.3, 60)  # the free target keeps moving
    contact = np.zeros((60, 1), bool)
    contact[5:25] = True
    contact[28:50] = True  # planted again while the first release is still fading
    out = FootPlanter(1, release_s=0.2)(free, contact, times)
    step = np.linalg.norm(np.diff(out[:, 0], axis=0), axis=-1)
    assert step[26:29].max() < 0.02
    np.testing.assert_allclose(out[28:50, 0], np.broadcast_to(out[28, 0], (22, 2)))
