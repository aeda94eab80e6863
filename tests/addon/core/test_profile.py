"""Performer profiles: JSON round trip, validation messages, calibration, landmark touches."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from lucy_live.addon.core.profile import (
    PerformerProfile,
    ProfileError,
    calibrate_reference_pose,
    refine_landmark,
)
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body import SensorSamples


@pytest.fixture(scope="module")
def sim():
    return open_performer("sim://hands_to_face?height=1.62&seed=3")


def test_round_trip_through_json(sim, tmp_path):
    profile = PerformerProfile.from_dict(sim.calibration())
    path = tmp_path / "performer.json"
    profile.save(path)
    again = PerformerProfile.load(path)
    assert again.to_dict() == profile.to_dict()
    assert again.height == pytest.approx(1.62)
    assert again.arm_length == pytest.approx(sim.dims.upper_arm + sim.dims.forearm)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(format="other"), "profile.format"),
        (lambda d: d["segments"].update(thigh=-0.4), "profile.segments.thigh"),
        (lambda d: d["segments"].pop("shank"), r"profile.segments.shank: missing"),
        (lambda d: d["offsets"].update({"palm.L": [0, 1]}), r"profile.offsets.palm.L"),
        (
            lambda d: d["sensors"]["head"].update(orientation_offset=[2, 0, 0, 0]),
            "expected a unit quaternion",
        ),
        (lambda d: d["landmarks"]["LM-face"].update(segment="elbow"), "LM-face.segment"),
        (lambda d: d["strain"].update(closed=d["strain"]["open"]), "open and closed"),
        (lambda d: d.update(height=float("nan")), "profile.height"),
    ],
)
def test_invalid_profiles_name_the_field(sim, edit, message):
    data = copy.deepcopy(sim.calibration())
    edit(data)
    with pytest.raises(ProfileError, match=message):
        PerformerProfile.from_dict(data)


def test_load_names_the_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(ProfileError, match=r"bad\.json: not JSON \(line 1, column 2"):
        PerformerProfile.load(path)


def test_reference_pose_calibration_recovers_the_sensor_mounting(sim):
    truth = PerformerProfile.from_dict(sim.calibration())
    blank = PerformerProfile.from_dict(
        {
            **sim.calibration(),
            "sensors": {
                p: {"position_offset": v["position_offset"], "orientation_offset": [1, 0, 0, 0]}
                for p, v in sim.calibration()["sensors"].items()
            },
        }
    )
    frames = SensorSamples.coerce(sim.reference_pose_samples(60))
    calibrated = calibrate_reference_pose(blank, frames)
    error = quat.angle_between(calibrated.sensor_orientations, truth.sensor_orientations)
    assert np.degrees(error).max() < 0.2  # sensor noise is 0.3 deg per sample, 60 averaged


def test_landmark_touch_moves_the_landmark_to_the_palm(sim):
    profile = PerformerProfile.from_dict(sim.calibration())
    times = np.arange(0, sim.period_s, 1 / 60)
    truth = sim.ground_truth(times)
    touching = truth.contacts["LM-palm.L~LM-face"]
    samples = sim.sample(times[touching])
    frames = SensorSamples.coerce(samples)
    seg_q = profile.segment_orientations(frames.orientations)
    head_point = profile.attention_points(frames.positions, seg_q)[:, 2]
    wrong = dict(profile.landmarks)
    wrong["LM-face"] = ("head", wrong["LM-face"][1] + [0.0, -0.05, 0.04])
    from dataclasses import replace

    moved = refine_landmark(
        replace(profile, landmarks=wrong), "LM-face", "L", frames, (head_point, seg_q[:, 2])
    )
    np.testing.assert_allclose(
        moved.landmarks["LM-face"][1], profile.landmarks["LM-face"][1], atol=4e-3
    )
    with pytest.raises(ProfileError, match="unknown landmark 'LM-nose'"):
        refine_landmark(profile, "LM-nose", "L", frames, (head_point, seg_q[:, 2]))
