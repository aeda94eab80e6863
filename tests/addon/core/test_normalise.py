"""Normalisation: the paper's sideways 0 / 1 / negative convention, on both bodies."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.normalise import (
    LimbFrames,
    character_limb_frames,
    performer_limb_frames,
)
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.bridge.performers import open_performer
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT


@pytest.fixture(scope="module")
def frames():
    profile = PerformerProfile.from_dict(open_performer("sim://clap?height=1.7").calibration())
    return performer_limb_frames(profile), character_limb_frames(Character.from_layout(LUCY_LAYOUT))


def test_hanging_spread_crossing_for_both_hands(frames):
    for limb in frames:
        arm = limb.lengths[0]
        relative = np.zeros((3, 5, 3))
        for i, sign in ((0, 1.0), (1, -1.0)):
            shoulder = limb.roots[i]
            relative[0, i] = shoulder + np.array([0, 0, -arm])  # hanging
            relative[1, i] = shoulder + np.array([sign * arm, 0, 0])  # spread out
            relative[2, i] = [-sign * 0.05, shoulder[1] - arm * 0.5, shoulder[2]]  # crossed
        n = limb.normalise(relative)
        np.testing.assert_allclose(n[0, :2], [[0, 0, -1], [0, 0, -1]], atol=1e-12)
        np.testing.assert_allclose(n[1, :2], [[1, 0, 0], [1, 0, 0]], atol=1e-12)
        assert np.all(n[2, :2, 0] < -0.2)  # crossing is negative
        assert np.allclose(n[2, :2, 1], 0.5)  # forward is positive
        np.testing.assert_allclose(limb.denormalise(n), relative, atol=1e-12)


def test_feet_and_head(frames):
    perf, lucy = frames
    standing = np.zeros((1, 5, 3))
    standing[0, 2] = perf.roots[2] + [0, 0, -perf.lengths[2]]
    standing[0, 3] = perf.roots[3] + [0, 0, -perf.lengths[3]]
    standing[0, 4] = [0, 0, perf.lengths[4]]
    n = perf.normalise(standing)
    np.testing.assert_allclose(n[0, 2:], [[0, 0, -1], [0, 0, -1], [0, 0, 1]], atol=1e-12)
    # Lucy's arm is long for her legs: the relative arm/leg lengths differ from a human's.
    assert lucy.lengths[0] / lucy.lengths[2] > perf.lengths[0] / perf.lengths[2] + 0.1


def test_limb_frames_are_checked():
    with pytest.raises(ValueError, match="lengths must be positive"):
        LimbFrames(np.zeros((5, 3)), np.array([1.0, 1.0, 0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"roots \(5, 3\)"):
        LimbFrames(np.zeros((4, 3)), np.ones(5))
