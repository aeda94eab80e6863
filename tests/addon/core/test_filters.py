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


def test_the_float_loop_and_the_array_loop_agree(monkeypatch):
    from lucy_live.addon.core import filters

    rng = np.random.default_rng(4)
    times = np.cumsum(rng.uniform(0.01, 0.03, size=200))
    quats = rng.normal(size=(200, 1, 4)).cumsum(axis=0) * 0.01
    fast = OneEuroFilter(OneEuroParams(0.3, 2.0))(quats, times)
    monkeypatch.setattr(filters, "_SCALAR_LIMIT", 0)
    slow = OneEuroFilter(OneEuroParams(0.3, 2.0))(quats, times)
    np.testing.assert_allclose(fast, slow, atol=1e-12)
