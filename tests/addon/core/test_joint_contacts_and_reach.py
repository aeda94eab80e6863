"""Hands resting near a joint, planted feet out of reach, feet planted on arrival.

Three solver rules issue 10 added for real captures, each on a synthetic take built from
one standing frame of a simulated performer (so nothing here needs ../shared/data), and
each checked on both solver paths (the whole take at once and frame by frame):

- the hip and knee joints are correspondences: a wrist resting near the performer's hip
  joint puts Lucy's wrist as near hers, scaled by the height ratio;
- the hips are lowered so a planted foot stays within the leg's reach: the body leaning
  away from a planted foot does not drag it;
- a foot is planted from the unfiltered ankle, on the frame it lands.
"""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import Retargeter, RetargetOptions
from lucy_live.addon.core.solver import batch
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body import FOOT_L, HAND_L, WAIST, SensorSamples
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

RATE_HZ = 60.0


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


@pytest.fixture(scope="module")
def standing():
    """(profile, one standing frame as arrays) of a 1.70 m simulated performer."""
    performer = open_performer("sim://arms_spread?height=1.7&seed=4&noise=0")
    profile = PerformerProfile.from_dict(performer.calibration())
    frame = SensorSamples.coerce(performer.sample(np.array([0.0])))
    return profile, frame


def _held(frame: SensorSamples, n: int) -> dict:
    """``frame`` repeated ``n`` times at RATE_HZ, as writable arrays."""
    return {
        "times_s": np.arange(n) / RATE_HZ,
        "positions": np.repeat(frame.positions, n, axis=0),
        "orientations": np.repeat(frame.orientations, n, axis=0),
        "valid": np.repeat(frame.valid, n, axis=0),
        "strain": np.repeat(frame.strain, n, axis=0),
    }


def _both_paths(profile, lucy, take: dict, options=None):
    """The pose of the whole take, after checking the frame-by-frame path agrees."""
    frames = SensorSamples(**take)
    whole = Retargeter(profile, lucy, options=options).solve(frames, path="batch")
    live = Retargeter(profile, lucy, options=options)
    heads = []
    for i in range(len(frames)):
        one = SensorSamples(*(getattr(frames, f)[i : i + 1] for f in take))
        heads.append(live.solve(one, path="live").bone_heads()[0])
    np.testing.assert_allclose(np.array(heads), whole.bone_heads(), atol=1e-9)
    return whole


def _performer_points(profile, lucy, take: dict):
    """The performer's waist-relative hip joints (N, 2, 3) and wrists (N, 2, 3), metres."""
    probe = Retargeter(profile, lucy)
    seg_q, points = batch.segments(probe.plan, probe.state, SensorSamples(**take))
    hips = points[:, WAIST, None] + quat.rotate(
        seg_q[:, WAIST, None], np.array([profile.offsets["hip.L"], profile.offsets["hip.R"]])
    )
    return hips, points[:, HAND_L : HAND_L + 2]


def test_a_wrist_resting_by_the_hip_joint_stays_by_lucys(standing, lucy):
    profile, frame = standing
    take = _held(frame, 60)
    hips, wrists = _performer_points(profile, lucy, take)
    # The left wrist 3 cm outside the left hip joint (a hand on the hip as CMU 131_01
    # holds it: nearer the joint than the surface landmark the anatomy rule places).
    offset = np.array([0.03, 0.0, 0.0])
    take["positions"][:, HAND_L] += hips[:, 0] + offset - wrists[:, 0]
    pose = _both_paths(profile, lucy, take)
    heads = pose.bone_heads()[-1]
    lucy_gap = np.linalg.norm(heads[lucy.roles["hand.L"]] - heads[lucy.roles["thigh.L"]])
    wanted = np.linalg.norm(offset) * lucy.height / profile.height
    assert abs(lucy_gap - wanted) < 0.01, (lucy_gap, wanted)


def test_leaning_away_from_a_planted_foot_lowers_the_hips_and_keeps_the_foot(standing, lucy):
    profile, frame = standing
    n = 90
    take = _held(frame, n)
    # The body (waist, neck, head, hands) slides 25 cm to the right over a second, both
    # feet stay where they are: the left leg ends up stretched past its length.
    shift = np.zeros((n, 3))
    shift[30:, 0] = -0.25 * np.clip((np.arange(n - 30)) / 60.0, 0.0, 1.0)
    upper = [i for i in range(7) if i not in (FOOT_L, FOOT_L + 1)]
    take["positions"][:, upper] += shift[:, None]
    pose = _both_paths(profile, lucy, take)
    assert pose.planted[:, 0].all(), "the left foot stays planted"
    ankle = pose.bone_heads()[:, lucy.roles["foot.L"], :2]
    moved = np.linalg.norm(ankle - ankle[0], axis=-1).max()
    # What is left is the soft IK's ease at a straight leg (3.6 mm short of the target, the
    # same as standing) turning with the leg.
    assert moved < 1.5e-3, f"the planted foot moved {moved * 1000:.2f} mm"
    assert pose.hips_position[-1, 2] < pose.hips_position[0, 2] - 0.005, "the hips went down"
    # Without the drop the same take drags the foot along.
    no_drop = RetargetOptions(reach_drop_fraction=0.0)
    dragged = Retargeter(profile, lucy, options=no_drop).solve(SensorSamples(**take))
    ankle = dragged.bone_heads()[:, lucy.roles["foot.L"], :2]
    assert np.linalg.norm(ankle - ankle[0], axis=-1).max() > 3 * moved


def test_standing_still_does_not_lower_the_hips(standing, lucy):
    profile, frame = standing
    take = _held(frame, 30)
    with_drop = Retargeter(profile, lucy).solve(SensorSamples(**take))
    without = Retargeter(profile, lucy, options=RetargetOptions(reach_drop_fraction=0.0)).solve(
        SensorSamples(**take)
    )
    np.testing.assert_allclose(with_drop.hips_position, without.hips_position, atol=1e-12)


def test_a_foot_is_planted_on_the_frame_it_lands(standing, lucy):
    profile, frame = standing
    n, landing = 60, 30
    take = _held(frame, n)
    # The left foot held 12 cm up, then put straight down (no horizontal motion).
    take["positions"][:landing, FOOT_L, 2] += 0.12
    pose = _both_paths(profile, lucy, take)
    assert not pose.planted[:landing, 0].any()
    # The one-euro filter lags the landing by several frames; the contact does not.
    assert pose.planted[landing:, 0].all(), np.flatnonzero(~pose.planted[:, 0])
