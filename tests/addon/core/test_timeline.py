"""Resampling takes onto the scene frame rate by capture time."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lucy_live.addon.core.timeline import Resampler, frame_grid, resample
from lucy_live.common import rotation_arrays as quat


def _take(times):
    n = len(times)
    positions = np.zeros((n, 2, 3))
    positions[:, 0, 0] = times  # x = t metres: linear, so interpolation is exact
    angle = times * 0.5
    orientations = np.stack([quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), angle)] * 2, axis=1)
    return positions, orientations, np.ones((n, 2), bool)


def test_resamples_irregular_capture_times_exactly_for_linear_motion():
    rng = np.random.default_rng(3)
    times = np.sort(rng.uniform(0, 2.0, 300))
    times[0], times[-1] = 0.0, 2.0
    positions, orientations, valid = _take(times)
    grid, pos, rot, _, report = resample(times + 100.0, positions, orientations, valid, 30)
    assert len(grid) == 61 and grid[-1] == pytest.approx(2.0)
    assert np.allclose(pos[:, 0, 0], grid, atol=1e-9)
    expected = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), grid * 0.5)
    assert np.allclose(np.abs(np.sum(rot[:, 0] * expected, axis=-1)), 1.0, atol=1e-6)
    assert report.output_frames == 61 and report.source_frames == 300


def test_gaps_are_bridged_and_reported():
    times = np.concatenate([np.arange(0, 1, 1 / 120), np.arange(1.5, 2, 1 / 120)])
    positions, orientations, valid = _take(times)
    valid[(times > 0.2) & (times < 0.4), 1] = False  # sensor 1 drops out for 200 ms
    grid, pos, _, _, report = resample(
        times, positions, orientations, valid, 30, names=["waist", "head"]
    )
    whats = sorted((g.what, round(g.duration_s, 2)) for g in report.gaps)
    assert ("all", 0.51) in whats
    assert any(w == "head" and 0.2 <= d <= 0.22 for w, d in whats)
    assert np.allclose(pos[:, 0, 0], grid, atol=1e-9)  # bridged linearly
    assert "gap(s) interpolated" in report.describe()


def test_sign_flipped_input_does_not_flip_the_output():
    times = np.arange(0, 1, 1 / 120)
    positions, orientations, valid = _take(times)
    orientations[::2] *= -1
    _, _, rot, _, _ = resample(times, positions, orientations, valid, 30)
    assert (np.sum(rot[1:, 0] * rot[:-1, 0], axis=-1) > 0.99).all()


def test_needs_two_frames():
    with pytest.raises(ValueError, match="at least 2 frames"):
        resample(np.zeros(1), np.zeros((1, 1, 3)), np.ones((1, 1, 4)), np.ones((1, 1), bool), 30)


def test_frame_grid_covers_the_span():
    assert frame_grid(np.array([0.0, 1.0]), 30).tolist()[-1] == pytest.approx(1.0)


def test_resampler_blocks_hold_exactly_the_whole_grids_samples():
    rng = np.random.default_rng(8)
    times = np.sort(rng.uniform(0, 3.0, 400))
    positions, orientations, valid = _take(times)
    orientations[::7] *= -1.0  # sign jumps the resampler makes continuous
    valid[50:90, 1] = False
    extra = rng.uniform(size=(400, 3))
    whole = resample(times, positions, orientations, valid, 30, extra=extra)
    resampler = Resampler(times, positions, orientations, valid, 30, extra=extra)
    assert np.array_equal(resampler.grid, whole[0]) and len(resampler) == len(whole[0])
    bounds = [0, 1, 17, 40, len(whole[0])]
    blocks = [resampler.block(a, b) for a, b in itertools.pairwise(bounds)]
    for i in range(3):
        assert np.array_equal(np.concatenate([b[i] for b in blocks]), whole[i + 1])


def test_shuffled_samples_with_repeated_times_resample_as_the_sorted_take():
    """Samples that arrive out of order, some at a repeated capture time, give exactly the
    sorted take's samples (the first of each repeated time kept); and the caller's arrays,
    which a take in capture order is resampled from without a copy, are left as they were."""
    rng = np.random.default_rng(11)
    times = np.sort(rng.uniform(0, 2.0, 240))
    positions, orientations, valid = _take(times)
    valid[30:60, 1] = False
    extra = rng.uniform(size=(240, 2))
    sorted_take = [a.copy() for a in (times, positions, orientations, valid, extra)]
    expected = resample(*sorted_take[:4], 30, extra=sorted_take[4])
    originals = (times, positions, orientations, valid, extra)
    for array, kept in zip(originals, sorted_take, strict=True):
        assert np.array_equal(array, kept)  # untouched by the resampler
    repeats = rng.choice(240, 20, replace=False)  # a second sample at 20 capture times
    order = rng.permutation(240 + 20)
    shuffled = [np.concatenate([a, a[repeats]])[order] for a in sorted_take]
    got = resample(*shuffled[:4], 30, extra=shuffled[4])
    for i in range(4):
        assert np.array_equal(got[i], expected[i])
    assert got[4].duplicate_times == 20 and expected[4].duplicate_times == 0
