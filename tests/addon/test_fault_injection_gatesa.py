"""Fault injection on the add-on's take and profile gates (issue 21, add-on-side gates):
a crafted take of absurd frames, a header whose "performers" is not an object, and
performer profiles outside the limits ``lucy calibrate`` holds a performer to."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lucy_live.addon import take_io
from lucy_live.addon.core.profile import PerformerProfile, ProfileError
from lucy_live.bridge.performers import open_performer
from lucy_live.common import plausibility, take, wire
from lucy_live.common.body import PERFORMER_HEIGHT_RANGE_M


def _frame(k: int) -> wire.Frame:
    frame = wire.Frame(sequence=k, capture_time_ns=5_000_000_000 + k * 16_666_667)
    frame.status[:] = wire.STATUS_OK
    frame.positions[:, 2] = 1.0
    frame.strain = np.full(9, 0.5, np.float32)
    frame.strain_status = wire.STATUS_OK
    return frame


def test_a_crafted_take_s_absurd_frames_are_counted_and_never_read(tmp_path):
    path = tmp_path / "crafted.take"
    with take.TakeWriter(path, {}) as writer:
        for k in range(60):
            frame = _frame(k)
            if k % 4 == 1:
                frame.positions[0] = (1e30, 0.0, 0.0)
            elif k % 4 == 2:
                frame.orientations[1] = (50.0, 0.0, 0.0, 0.0)
            elif k % 4 == 3:
                frame.strain[2] = 1e30
            writer.append_frame(wire.encode(frame))
    arrays = take_io.load_take(path)
    assert len(arrays.times_s) == 15 and arrays.report.bad_frames == 45
    assert np.abs(arrays.positions).max() < plausibility.STUDIO_VOLUME_M
    assert np.abs(arrays.strain).max() <= 1.0


@pytest.mark.parametrize("performers", [[1, 2, 3], "anna", 7, {"sim": [1, 2, 3]}])
def test_a_header_whose_performers_is_not_an_object_is_named(tmp_path, performers):
    path = tmp_path / "odd.take"
    with take.TakeWriter(path, {"performers": performers}) as writer:
        for k in range(5):
            writer.append_frame(wire.encode(_frame(k)))
    with pytest.raises(take_io.CastError, match=r"header 'performers'.*expected \"performers\""):
        take_io.load_take(path)


def _profile() -> dict:
    return open_performer("sim://clap?height=1.70").calibration()


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"height": 500.0}, r"profile.height: expected a stature of 1-2.3 m, got 500.0"),
        ({"height": 0.2}, "profile.height"),
        ({"segments.thigh": 100.0}, r"profile.segments.thigh: expected .* m for a 1.7 m"),
        ({"segments.forearm": 0.001}, "profile.segments.forearm"),
        ({"segments.foot_length": 3.0}, "profile.segments.foot_length"),
    ],
)
def test_a_profile_outside_the_performer_limits_is_refused(change, field):
    data = json.loads(json.dumps(_profile()))
    for key, value in change.items():
        if key.startswith("segments."):
            data["segments"][key.split(".", 1)[1]] = value
        else:
            data[key] = value
    with pytest.raises(ProfileError, match=field):
        PerformerProfile.from_dict(data)


@pytest.mark.parametrize("height", [1.0, 1.55, 1.70, 1.95, 2.3])
@pytest.mark.parametrize("limbs", ["", "&arm=0.6&leg=1.4", "&arm=1.4&leg=0.6"])
def test_every_virtual_performer_s_profile_is_within_the_limits(height, limbs):
    profile = open_performer(f"sim://clap?height={height}{limbs}").calibration()
    assert PerformerProfile.from_dict(profile).height == pytest.approx(height)


def test_the_height_limit_is_the_one_lucy_calibrate_uses():
    message = plausibility.profile_size_problem(500.0, {})
    low, high = PERFORMER_HEIGHT_RANGE_M
    assert f"{low:g}-{high:g} m" in message
    assert plausibility.profile_size_problem(1.7, {"thigh": 0.42}) is None
