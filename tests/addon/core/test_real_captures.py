"""The retargeter on real CMU captures (short stretches; skipped without shared data)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.bridge.performers import open_performer
from lucy_live.quality import metrics
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...conftest import mocap_clip_or_skip


def clip(relative: str):
    return open_performer(f"bvh://{mocap_clip_or_skip(relative)}")


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def test_claps_in_14_17_stay_claps_on_lucy(lucy):
    performer = clip("cmu_daz/14_17.bvh")
    times = np.arange(0, 4.0, 1 / performer.rate_hz)  # claps at 1.8 and 3.0-3.3 s
    truth = performer.ground_truth(times)
    claps = truth.contacts["LM-palm.L~LM-palm.R"]
    assert claps.sum() > 10
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = performer.sample(times)
    own = np.linalg.norm(truth.landmarks["LM-palm.L"] - truth.landmarks["LM-palm.R"], axis=-1)
    perfect = own[claps].mean() * lucy.height / profile.height
    tables = metrics.contact_errors(Retargeter(profile, lucy).solve(samples), truth.contacts)
    naive = metrics.contact_errors(NaiveRetargeter(profile, lucy).solve(samples), truth.contacts)
    assert abs(tables["LM-palm.L~LM-palm.R"] - perfect) < 0.01
    assert naive["LM-palm.L~LM-palm.R"] > perfect + 0.04


def test_walking_in_16_15_plants_lucys_feet_on_the_floor(lucy):
    performer = clip("cmu_daz/16_15.bvh")
    times = performer.frame_times()
    truth = performer.ground_truth(times)
    planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
    profile = PerformerProfile.from_dict(performer.calibration())
    pose = Retargeter(profile, lucy).solve(performer.sample(times))
    assert metrics.foot_slide(pose, planted) < 0.005
    assert metrics.lowest_foot_point(pose) > -1e-4
    # She walks as far as her legs carry her: the leg-length ratio of the performer's path.
    travel = np.linalg.norm(pose.hips_position[-1, :2] - pose.hips_position[0, :2])
    own = np.linalg.norm(truth.joints["waist"][-1, :2] - truth.joints["waist"][0, :2])
    leg_ratio = (lucy.thigh("L") + lucy.shank("L")) / profile.leg_length
    assert travel == pytest.approx(own * leg_ratio, rel=0.05)


def test_a_capture_at_another_scale_gives_lucy_the_same_motion(lucy):
    # Thresholds relative to the performer's size (contact radius, foot contact): the same
    # clip played 0.85x and 1.15x its size retargets to the same motion on Lucy, and its
    # claps keep Lucy's wrists within 1.5 cm of the performer's own scaled distance.
    path = mocap_clip_or_skip("cmu_daz/14_17.bvh")
    base = open_performer(f"bvh://{path}").scale
    times = np.arange(1.5, 3.5, 1 / 30)  # claps at 1.8 and 3.0-3.3 s
    wrists = {}
    for k in (0.85, 1.15):
        performer = open_performer(f"bvh://{path}?scale={base * k}")
        profile = PerformerProfile.from_dict(performer.calibration())
        pose = Retargeter(profile, lucy).solve(performer.sample(times))
        heads = pose.bone_heads()
        wrists[k] = heads[:, [lucy.roles["hand.L"], lucy.roles["hand.R"]]] - heads[:, :1]
        truth = performer.ground_truth(times)
        own = np.linalg.norm(truth.joints["wrist.L"] - truth.joints["wrist.R"], axis=-1)
        claps = own < 0.045 * profile.height
        assert claps.sum() >= 5
        lucy_d = np.linalg.norm(wrists[k][:, 0] - wrists[k][:, 1], axis=-1)
        gap = np.abs(lucy_d - own * lucy.height / profile.height)[claps].mean()
        assert gap < 0.015, (k, gap)
    assert np.abs(wrists[0.85] - wrists[1.15]).max() < 0.003
