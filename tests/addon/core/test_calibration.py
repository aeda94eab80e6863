"""Calibration from the sensors: steps, hold detection, held poses, the profile against
the simulated performer's own (ground-truth) profile."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lucy_live.addon.core.calibration import (
    STEP_NAMES,
    STEPS,
    CalibrationError,
    CalibrationSession,
    HoldDetector,
    calibrate,
    calibrate_take,
    find_held_poses,
)
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.bridge.performers import open_performer
from lucy_live.common.body import SensorSamples

PERFORMERS = (
    "sim://calibration?height=1.55&arm=1.2&shoulders=0.9&seed=3&loops=1",
    "sim://calibration?height=1.95&leg=0.9&arm=0.85&seed=5&loops=1&dropout=0.02",
)


def _take(url: str):
    sim = open_performer(url)
    return sim, sim.sample(sim.frame_times()), PerformerProfile.from_dict(sim.calibration())


def _cut(samples: SensorSamples, stop: int) -> SensorSamples:
    return SensorSamples(
        samples.times_s[:stop],
        samples.positions[:stop],
        samples.orientations[:stop],
        samples.valid[:stop],
        samples.strain[:stop],
    )


def _assert_matches(profile: PerformerProfile, truth: PerformerProfile) -> None:
    assert profile.height == pytest.approx(truth.height, abs=0.01)
    for name, length in truth.segments.items():
        assert profile.segments[name] == pytest.approx(length, abs=0.01), name
    for name in ("shoulder.L", "shoulder.R", "hip.L", "hip.R", "head"):
        assert np.linalg.norm(profile.offsets[name] - truth.offsets[name]) < 0.01, name
    assert profile.waist_height == pytest.approx(truth.waist_height, abs=0.01)
    assert profile.neck_base_height == pytest.approx(truth.neck_base_height, abs=0.01)
    assert set(profile.landmarks) == set(truth.landmarks)
    for name, (segment, offset) in truth.landmarks.items():
        assert profile.landmarks[name][0] == segment, name
        assert np.linalg.norm(profile.landmarks[name][1] - offset) < 0.02, name
    dots = np.abs(np.sum(profile.sensor_orientations * truth.sensor_orientations, axis=-1))
    assert np.degrees(2 * np.arccos(np.clip(dots, 0, 1))).max() < 0.5
    np.testing.assert_allclose(profile.strain_open, truth.strain_open, atol=0.01)
    np.testing.assert_allclose(profile.strain_closed, truth.strain_closed, atol=0.01)


def test_steps_have_names_and_instructions():
    assert STEP_NAMES[0] == "reference" and len(set(STEP_NAMES)) == len(STEPS) == 12
    assert all(s.instruction and "\n" not in s.instruction for s in STEPS)


@pytest.mark.parametrize("url", PERFORMERS)
def test_offline_calibration_matches_the_performer(url):
    _, samples, truth = _take(url)
    poses = find_held_poses(samples, mounting=truth.sensor_positions)
    assert [name for name, _ in poses] == list(STEP_NAMES)
    # Each held pose is the simulated hold of its key (2.5 s a key, 1.5 s held), give or
    # take the slow start and end of the moves (within the stillness thresholds).
    for index, (_, frames) in enumerate(poses):
        assert 2.5 * index - 0.4 <= frames.times_s[0] <= 2.5 * index + 0.05
        assert 2.5 * index + 1.45 <= frames.times_s[-1] <= 2.5 * index + 1.9
    profile = calibrate_take(samples, mounting=truth.sensor_positions)
    _assert_matches(profile, truth)
    # The JSON round trip keeps the held poses for the tables.
    again = PerformerProfile.from_dict(profile.to_dict())
    assert set(again.extra["calibration"]["poses"]) == set(STEP_NAMES)


def test_sensors_on_their_points_need_no_mounting():
    _, samples, truth = _take("sim://calibration?height=1.70&seed=1&loops=1&mount=points")
    assert np.all(truth.sensor_positions == 0)
    _assert_matches(calibrate_take(samples), truth)


def test_live_session_frame_by_frame():
    _, samples, truth = _take(PERFORMERS[0])
    session = CalibrationSession(height_guess=1.75, mounting=truth.sensor_positions)
    captured = []
    progress = []
    for i in range(0, len(samples), 3):  # three samples a feed, as the live tick might
        status = session.feed(_slice(samples, i, i + 3))
        progress.append(status.progress)
        if status.captured:
            captured.append((status.captured_step, samples.times_s[i]))
    assert [name for name, _ in captured] == list(STEP_NAMES)
    assert session.done and session.current is None
    assert 0.0 < max(p for p in progress if p < 1.0) <= 1.0
    _assert_matches(session.profile(), truth)
    # Redo: the hips again (and everything after); feeding the take's second half again
    # captures them from the performer's next holds.
    session.redo("hands_on_hips")
    assert session.current.name == "hands_on_hips" and "hands_on_knees" not in session.held
    start = int(np.searchsorted(samples.times_s, 2.5 * 7 - 0.8))
    for i in range(start, len(samples), 3):
        session.feed(_slice(samples, i, i + 3))
    assert session.done
    _assert_matches(session.profile(), truth)


def _slice(samples, a, b):
    return SensorSamples(
        samples.times_s[a:b],
        samples.positions[a:b],
        samples.orientations[a:b],
        samples.valid[a:b],
        samples.strain[a:b],
    )


def test_hold_needs_stillness_for_the_whole_hold():
    # Calisthenics never holds a pose for a second: no hold is reported.
    sim = open_performer("sim://calisthenics?height=1.70&seed=2&loops=2")
    samples = sim.sample(sim.frame_times())
    detector = HoldDetector(height=1.70, hold_s=1.0)
    assert not any(detector.feed(_slice(samples, i, i + 1)).held for i in range(len(samples)))
    # Standing still is: once, and not again until the performer has moved.
    still = sim.reference_pose_samples(200)
    still = SensorSamples(np.arange(200) / 60.0, *(getattr(still, f) for f in _FIELDS))
    detector = HoldDetector(height=1.70, hold_s=1.0)
    held = [detector.feed(_slice(still, i, i + 1)).held for i in range(200)]
    assert sum(held) == 1 and held.index(True) == 60


_FIELDS = ("positions", "orientations", "valid", "strain")


def test_a_glove_dropping_out_mid_hold_starts_the_hold_again():
    # The live wizard feeds a frame without strain when the gauges have no reading; a hold
    # that had strain must neither crash on it nor mix the two (it starts again).
    sim = open_performer("sim://calisthenics?height=1.70&seed=2")
    still = sim.reference_pose_samples(200)
    still = SensorSamples(np.arange(200) / 60.0, *(getattr(still, f) for f in _FIELDS))
    assert still.strain.shape[1] > 0
    detector = HoldDetector(height=1.70, hold_s=1.0)
    held = []
    for i in range(200):
        frame = _slice(still, i, i + 1)
        if 30 <= i < 40:  # the glove drops out for ten frames
            frame = dataclasses.replace(frame, strain=np.zeros((1, 0)))
        held.append(detector.feed(frame).held)
    # Held once, a second after the glove came back (frame 40), not after frame 0.
    assert sum(held) == 1 and held.index(True) == 100


def test_thresholds_scale_with_the_performer():
    # A 2 cm sway is stillness for a 2 m performer's detector, movement for a 1 m one's.
    sim = open_performer("sim://calibration?height=1.70&seed=2")
    still = sim.reference_pose_samples(120)
    positions = still.positions.copy()
    positions[:, :, 0] += 0.01 * np.sin(np.arange(120) / 6.0)[:, None]
    sway = SensorSamples(
        np.arange(120) / 60.0, positions, *(getattr(still, f) for f in _FIELDS[1:])
    )
    for height, expected in ((2.0, True), (1.0, False)):
        detector = HoldDetector(height=height, hold_s=1.0)
        held = any(detector.feed(_slice(sway, i, i + 1)).held for i in range(120))
        assert held is expected, height


def test_missing_step_is_named():
    _, samples, truth = _take(PERFORMERS[0])
    stop = int(np.searchsorted(samples.times_s, 2.5 * 8))  # before the hands on the knees
    with pytest.raises(CalibrationError, match=r"'hands_on_knees'.*not found"):
        find_held_poses(_cut(samples, stop), mounting=truth.sensor_positions)
    poses = dict(find_held_poses(samples, mounting=truth.sensor_positions))
    del poses["hands_on_head"]
    with pytest.raises(CalibrationError, match="'hands_on_head'"):
        calibrate(poses, mounting=truth.sensor_positions)


def test_gauges_that_do_not_move_get_default_ranges():
    _, samples, truth = _take(PERFORMERS[0])
    flat = SensorSamples(
        samples.times_s,
        samples.positions,
        samples.orientations,
        samples.valid,
        np.full_like(samples.strain, 0.4),
    )
    profile = calibrate_take(flat, mounting=truth.sensor_positions)
    assert np.all(profile.strain_open == 0.0) and np.all(profile.strain_closed == 1.0)
    assert profile.extra["calibration"]["strain_calibrated"] == [False] * 9


def test_live_session_without_gauges_captures_the_hanging_arms_after_the_reference():
    # No strain device: the reference and the hanging arms look the same; the session
    # takes the second hold as the next step instead of waiting for a movement.
    _, samples, truth = _take(PERFORMERS[0])
    flat = SensorSamples(
        samples.times_s,
        samples.positions,
        samples.orientations,
        samples.valid,
        np.zeros((len(samples), 0)),
    )
    session = CalibrationSession(height_guess=1.60, mounting=truth.sensor_positions)
    captured = []
    for i in range(len(flat)):
        status = session.feed(_slice(flat, i, i + 1))
        if status.captured:
            captured.append((status.captured_step, flat.times_s[i]))
    assert [name for name, _ in captured] == list(STEP_NAMES)
    assert captured[1][1] - captured[0][1] == pytest.approx(1.0, abs=0.05)
    profile = session.profile()
    assert np.all(profile.strain_open == 0) and np.all(profile.strain_closed == 1)


ENDLESS = PERFORMERS[0].replace("&loops=1", "")


def _performed(url: str, sim_times: np.ndarray, times: np.ndarray):
    """The performer at ``sim_times`` of its script, stamped ``times`` (a performer who
    holds a pose longer, or skips one, than the script says)."""
    sim = open_performer(url)
    s = sim.sample(sim_times)
    truth = PerformerProfile.from_dict(sim.calibration())
    return SensorSamples(times, s.positions, s.orientations, s.valid, s.strain), truth


def _feed_all(session, samples, every=3):
    statuses = []
    for i in range(0, len(samples), every):
        statuses.append(session.feed(_slice(samples, i, i + every)))
    return statuses


def test_live_session_with_gauges_waits_for_the_fists_after_a_long_reference():
    # The issue: a reference held a second longer than the hold (the live bridge once
    # replayed its first half second) served the hanging arms too, without the fists;
    # every later step then took the previous step's hold. With gauges the hanging arms
    # are the hold after the gauges moved.
    times = np.arange(int(31.0 * 60)) / 60.0
    # The first second: the reference of the script's second round (other noise).
    script = np.where(times < 1.0, times + 30.0, times - 1.0)
    samples, truth = _performed(ENDLESS, script, times)
    session = CalibrationSession(height_guess=1.75, mounting=truth.sensor_positions)
    statuses = _feed_all(session, samples)
    assert [s.captured_step for s in statuses if s.captured] == list(STEP_NAMES)
    hanging = session.held["arms_hanging"].frames
    assert hanging.times_s[0] > 1.0 + 1.5  # after the fists were made (key 1, +1 s late)
    np.testing.assert_allclose(hanging.strain.mean(axis=0), truth.strain_closed, atol=0.02)
    _assert_matches(session.profile(), truth)


def test_live_session_takes_a_step_from_the_first_hold_that_looks_like_it():
    # A performer who skips the spread arms (holds the hands on the shoulders instead)
    # and does the sequence again: the shoulders' hold is not taken for the spread arms;
    # the spread arms of the second round are.
    skipped = np.arange(60 * 60) / 60.0
    skipped = skipped[(skipped < 4.0) | (skipped >= 7.5)]
    samples, truth = _performed(ENDLESS, skipped, np.arange(len(skipped)) / 60.0)
    session = CalibrationSession(height_guess=1.75, mounting=truth.sensor_positions)
    statuses = _feed_all(session, samples)
    captured = [s.captured_step for s in statuses if s.captured]
    assert captured == list(STEP_NAMES), captured
    rejected = [s.step.name for s in statuses if s.rejected]
    assert rejected and set(rejected) == {"arms_spread"}, rejected
    # The spread arms come from the second round (sim time 30 + 5.0 .. 6.5 s).
    spread = session.held["arms_spread"].frames
    assert spread.times_s[0] > 30.0 - 3.5
    _assert_matches(session.profile(), truth)
