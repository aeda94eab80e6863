"""The live delays' rule: seconds behind now, and the camera's and lens's capture times
relative to the body's (what the bake of a live recording keys them at)."""

from __future__ import annotations

import dataclasses

import pytest

from lucy_live.addon.core.delays import DelayError, LiveDelays

FRAME_S = 1 / 25


def test_delays_in_seconds_behind_now():
    delays = LiveDelays(body_frames=2.0, camera_frames=3.5, lens_frames=1.0)
    assert delays.behind_now_s(FRAME_S) == pytest.approx((0.08, 0.14, 0.04))


def test_a_longer_delay_is_an_earlier_capture_time_than_the_body():
    delays = LiveDelays(body_frames=2.0, camera_frames=3.5, lens_frames=1.0)
    camera_after_s, lens_after_s = delays.after_body_s(FRAME_S)
    assert camera_after_s == pytest.approx(-0.06)
    assert lens_after_s == pytest.approx(0.04)
    # A recording reaches back as far as the earliest stream taken before the body.
    assert delays.lead_before_body_s(FRAME_S) == pytest.approx(0.06)


def test_equal_delays_take_every_stream_with_the_body():
    delays = LiveDelays()
    assert delays.after_body_s(FRAME_S) == (0.0, 0.0)
    assert delays.lead_before_body_s(FRAME_S) == 0.0
    assert LiveDelays(2.0, 1.0, 0.5).lead_before_body_s(FRAME_S) == 0.0


def test_delays_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LiveDelays().body_frames = 3.0


def test_the_dict_form_round_trips():
    delays = LiveDelays(2.5, 3.0, 0.0)
    assert delays.to_dict() == {"body_frames": 2.5, "camera_frames": 3.0, "lens_frames": 0.0}
    assert LiveDelays.from_dict(delays.to_dict()) == delays
    assert LiveDelays.from_dict({"body_frames": 2, "camera_frames": 1, "lens_frames": 1}) == (
        LiveDelays(2.0, 1.0, 1.0)
    )


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([2, 2, 2], r"delays: expected an object of body_frames, camera_frames, lens_frames"),
        ({"body_frames": 2, "camera_frames": 2}, r"delays.lens_frames: expected a number"),
        ({"body_frames": "2", "camera_frames": 2, "lens_frames": 2}, r"delays.body_frames"),
        ({"body_frames": True, "camera_frames": 2, "lens_frames": 2}, r"got True"),
        ({"body_frames": 2, "camera_frames": -1, "lens_frames": 2}, r"0 or more, got -1"),
        ({"body_frames": 2, "camera_frames": 2, "lens_frames": float("nan")}, r"finite"),
    ],
)
def test_a_bad_dict_is_refused_naming_the_field(data, message):
    with pytest.raises(DelayError, match=message):
        LiveDelays.from_dict(data)
