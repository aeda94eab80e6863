"""Simulated performers: URL parsing, body proportions, exact contacts, noise, sensors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lucy_live.bridge.performers import open_performer
from lucy_live.bridge.performers.body import BodyDimensions
from lucy_live.bridge.performers.sim import MOTIONS
from lucy_live.common import rotation_arrays as rot
from lucy_live.common.body import BODY_POINTS, LANDMARKS, STRAIN_CHANNELS

ALL_MOTIONS = (
    "calisthenics",
    "clap",
    "hands_to_face",
    "hands_on_head",
    "hands_on_knees",
    "hands_on_hips",
    "arms_spread",
    "arms_overhead",
    "walk_in_place",
    "step",
    "turn",
)


def test_every_agreed_motion_exists():
    assert set(ALL_MOTIONS) <= set(MOTIONS)


def test_agreed_api_shapes_and_flags():
    performer = open_performer("sim://clap?height=1.7&seed=1&speed=max")
    assert performer.rate_hz == 60.0
    assert performer.duration_s is None  # endless by default
    assert performer.realtime is False
    times = np.arange(30) / performer.rate_hz
    s = performer.sample(times)
    assert s.positions.shape == (30, 7, 3)
    assert s.orientations.shape == (30, 7, 4)
    assert s.valid.shape == (30, 7) and s.valid.all()
    assert s.strain.shape == (30, 9)
    assert np.all((s.strain >= 0) & (s.strain <= 1))
    np.testing.assert_allclose(np.linalg.norm(s.orientations, axis=-1), 1.0, atol=1e-9)
    assert BODY_POINTS == ("waist", "neck", "head", "hand.L", "hand.R", "foot.L", "foot.R")
    assert open_performer("sim://clap?loops=2").duration_s == pytest.approx(
        2 * open_performer("sim://clap").period_s
    )


def test_calibration_is_json_and_complete():
    profile = open_performer("sim://step?height=1.9&arm=0.9").calibration()
    text = json.dumps(profile)
    back = json.loads(text)
    assert back["format"] == "lucy-live.performer-profile"
    assert back["height"] == pytest.approx(1.9)
    assert set(back["sensors"]) == set(BODY_POINTS)
    assert set(back["landmarks"]) == set(LANDMARKS)
    assert back["strain"]["channels"] == list(STRAIN_CHANNELS)


@pytest.mark.parametrize(
    "url, message",
    [
        ("sim://dance", "unknown sim motion 'dance'"),
        ("sim://clap?height=tall", "height='tall' is not a number"),
        ("sim://clap?colour=red", "unknown sim parameter 'colour'"),
        ("sim://clap?speed=fast", "expected a number or max"),
        ("sim://clap?height=4", "height must be 0.5..2.6 m"),
        ("sim://clap?arm=3", "limb ratio arm must be 0.6..1.4"),
        ("ftp://clap", "unknown performer scheme 'ftp'"),
        ("clap", "has no scheme"),
    ],
)
def test_bad_urls_are_refused_with_the_expected_form(url, message):
    with pytest.raises(ValueError, match=message):
        open_performer(url)


def test_body_of_any_height_keeps_its_stature_and_ratios():
    for height, arm, leg in ((1.55, 1.1, 0.95), (1.7, 1.0, 1.0), (1.9, 0.92, 1.06)):
        d = BodyDimensions.from_height(height, arm=arm, leg=leg)
        assert d.neck_base_height + d.neck + d.head == pytest.approx(height)
        assert d.upper_arm == pytest.approx(0.186 * height * arm)
        assert d.thigh == pytest.approx(0.245 * height * leg)


@pytest.mark.parametrize("motion", ["clap", "hands_to_face", "hands_on_knees", "hands_on_hips"])
@pytest.mark.parametrize("height", [1.55, 1.9])
def test_contacts_are_exact_on_the_performers_own_body(motion, height):
    performer = open_performer(f"sim://{motion}?height={height}&arm=1.05&leg=0.96")
    times = np.arange(0, performer.period_s, 1 / 60)
    truth = performer.ground_truth(times)
    hand_contacts = {k: v for k, v in truth.contacts.items() if "floor" not in k}
    assert hand_contacts and all(v.any() for v in hand_contacts.values())
    for name, frames in hand_contacts.items():
        a, b = name.split("~")
        gap = np.linalg.norm(truth.landmarks[a] - truth.landmarks[b], axis=-1)[frames]
        assert gap.max() < 1e-6, name
    # The arms really reach: the wrist is where the hand's landmark says.
    reach = np.linalg.norm(truth.joints["wrist.L"] - truth.joints["shoulder.L"], axis=-1)
    assert reach.max() <= performer.dims.upper_arm + performer.dims.forearm + 1e-9


def test_feet_stay_on_the_floor_and_steps_lift_them():
    performer = open_performer("sim://walk_in_place?height=1.7")
    times = np.arange(0, 2 * performer.period_s, 1 / 60)
    truth = performer.ground_truth(times)
    for side in "LR":
        planted = truth.contacts[f"foot.{side}~floor"]
        ankle = truth.joints[f"ankle.{side}"]
        assert planted.any() and (~planted).any()
        np.testing.assert_allclose(ankle[planted, 2], performer.dims.ankle_height, atol=1e-9)
        assert ankle[~planted, 2].max() > performer.dims.ankle_height + 0.1
        assert truth.landmarks[f"LM-sole.{side}"][:, 2].min() > -1e-9


def test_turn_makes_a_full_circle():
    performer = open_performer("sim://turn?height=1.7")
    times = np.linspace(0, performer.period_s, 200)
    samples = performer.sample(times)
    profile = performer.calibration()
    mount = np.array(profile["sensors"]["waist"]["orientation_offset"])
    pelvis = rot.multiply(samples.orientations[:, 0], rot.conjugate(mount))
    heading = np.unwrap(rot.yaw_of(pelvis))
    assert heading[-1] - heading[0] == pytest.approx(2 * np.pi, abs=0.05)


def test_noise_is_realistic_and_deterministic():
    a = open_performer("sim://arms_spread?seed=4")
    quiet = open_performer("sim://arms_spread?seed=4&noise=0")
    times = np.arange(120) / 60
    noisy, exact = a.sample(times), quiet.sample(times)
    error = np.linalg.norm(noisy.positions - exact.positions, axis=-1)
    assert 0.0005 < error.std() * 1.5 < 0.003  # about a millimetre
    np.testing.assert_array_equal(noisy.positions, a.sample(times).positions)
    neck = open_performer("sim://arms_spread?seed=4&noise=0&neck_noise_deg=2").sample(times)
    angles = rot.angle_between(neck.orientations[:, 1], exact.orientations[:, 1])
    assert np.degrees(angles.max()) <= 2.0 + 1e-6
    assert np.degrees(angles.max()) > 1.0


def test_dropout_marks_readings_invalid_and_nan():
    s = open_performer("sim://clap?dropout=0.2&seed=2").sample(np.arange(300) / 60)
    assert 0.1 < (~s.valid).mean() < 0.3
    assert np.isnan(s.positions[~s.valid]).all()
    assert np.isfinite(s.positions[s.valid]).all()


def test_reference_pose_samples_match_the_profile_mounts():
    performer = open_performer("sim://clap?seed=5&noise=0")
    s = performer.reference_pose_samples(5)
    mounts = np.array(
        [performer.calibration()["sensors"][p]["orientation_offset"] for p in BODY_POINTS]
    )
    angle = rot.angle_between(s.orientations[0], mounts)
    assert np.degrees(angle).max() < 1e-6
