"""One Euro filter: less jitter when still, at most one frame of lag at 30 Hz when fast."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.filters import OneEuroFilter, OneEuroParams


def test_jitter_is_reduced_on_a_held_pose():
    rng = np.random.default_rng(0)
    times = np.arange(600) / 60
    held = np.array([0.2, -0.3, 1.1]) + rng.normal(scale=0.002, size=(600, 1, 3))
    out = OneEuroFilter()(held, times)
    assert out[60:].std(axis=0).max() < 0.35 * held[60:].std(axis=0).min()


@pytest.mark.parametrize("speed", [1.0, 2.0, 3.0])
def test_at_most_one_frame_of_lag_at_30_hz_on_fast_motion(speed):
    """A hand moving at ``speed`` m/s, sampled at 30 Hz: the filtered track lags the true
    one by at most one frame (33 ms) once the motion is under way."""
    times = np.arange(90) / 30
    position = np.zeros((90, 1, 3))
    position[:, 0, 0] = speed * times
    out = OneEuroFilter()(position, times)
    lag_s = (position[30:, 0, 0] - out[30:, 0, 0]) / speed
    assert lag_s.max() <= 1 / 30 + 1e-9


def test_streamed_equals_batch_and_parameters_are_checked():
    rng = np.random.default_rng(1)
    times = np.arange(100) / 60
    values = rng.normal(size=(100, 2, 3))
    batch = OneEuroFilter(OneEuroParams(0.5, 2.0, 1.0))(values, times)
    live = OneEuroFilter(OneEuroParams(0.5, 2.0, 1.0))
    streamed = np.concatenate([live(values[i : i + 7], times[i : i + 7]) for i in range(0, 100, 7)])
    np.testing.assert_allclose(streamed, batch, atol=1e-12)
    with pytest.raises(ValueError, match="min_cutoff_hz"):
        OneEuroParams(min_cutoff_hz=0.0)


def _one_euro_reference(values, times, params):
    """The One Euro recursion written out on arrays, frame by frame (Casiez et al.), with
    the warm start and the repeated-stamp rule of the module docstring."""
    out = np.empty_like(values)
    value, speed = values[0].copy(), np.zeros((*values.shape[1:-1], 1))
    out[0] = value
    for i in range(1, len(values)):
        dt = times[i] - times[i - 1]
        dt = dt if dt > 1e-6 else 1.0 / 60.0
        step = values[i] - value
        raw = np.linalg.norm(step, axis=-1, keepdims=True) / dt
        speed = speed + (raw - speed) / (1.0 + 1.0 / (2 * np.pi * params.derivative_cutoff_hz * dt))
        cutoff = params.min_cutoff_hz + params.beta * speed
        alpha = 1.0 / (1.0 + 1.0 / (2 * np.pi * dt * cutoff))
        value = value + np.maximum(alpha, 1.0 / (i + 1.0)) * step
        out[i] = value
    return out


@pytest.mark.parametrize("shape", [(1, 4), (6, 3)], ids=["quaternion", "six-points"])
def test_the_filter_follows_the_one_euro_recursion(shape):
    """The one float recursion, for a quaternion and for many groups at once, equals the
    formula written out on arrays."""
    rng = np.random.default_rng(4)
    times = np.cumsum(rng.uniform(0.01, 0.03, size=200))
    times[50] = times[49]  # a repeated stamp
    values = rng.normal(size=(200, *shape)).cumsum(axis=0) * 0.01
    params = OneEuroParams(0.3, 2.0)
    got = OneEuroFilter(params)(values, times)
    np.testing.assert_allclose(got, _one_euro_reference(values, times, params), atol=1e-12)
