"""The live session's on-air state, its devices' health and its capture -> shown latency,
as pure functions of fabricated clocks (``addon/live/on_air.py``): what the Live panel and
``lucy live --summary`` say must follow from what arrived, never from the last good tick."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lucy_live.addon.live import on_air
from lucy_live.addon.live.stats import Health
from lucy_live.common import wire

from .helpers import make_frame

S = 1_000_000_000  # ns per second
STALE, LOST = 0.25, 1.0


def _judge(newest, last_applied, usable=7, now=10 * S):
    return on_air.judge(
        newest_arrival_ns=newest,
        last_applied_ns=last_applied,
        usable_points=usable,
        now_ns=now,
        stale_after_s=STALE,
        lost_after_s=LOST,
    )


def test_before_any_frame_the_session_waits_and_shows_nothing():
    verdict = _judge(None, None)
    assert verdict.state == on_air.WAITING and not verdict.show
    assert "no frame yet" in verdict.line(10 * S)


def test_fresh_frames_with_usable_points_are_live():
    verdict = _judge(10 * S - 20_000_000, 10 * S - 30_000_000)
    assert verdict.state == on_air.LIVE and verdict.show
    assert verdict.line(10 * S) == "live"


def test_frames_stopping_hold_the_last_pose_then_say_no_signal():
    """The bridge died at 9 s: within the stale time still live, then holding the pose
    applied last (since when it was applied), then no signal (since the newest frame)."""
    died, applied = 9 * S, 9 * S - 10_000_000
    assert _judge(died, applied, now=died + 200_000_000).state == on_air.LIVE
    holding = _judge(died, applied, now=died + 500_000_000)
    assert holding.state == on_air.HOLDING and not holding.show
    assert holding.since_ns == applied
    assert holding.line(died + 500_000_000) == (
        "holding the last pose since 0.51 s ago: no frame for 0.50 s"
    )
    silent = _judge(died, applied, now=died + 3 * S)
    assert silent.state == on_air.NO_SIGNAL and not silent.show
    assert silent.since_ns == died
    assert silent.line(died + 3 * S) == ("no signal for 3.0 s (the last pose, 3.0 s old, is held)")


def test_every_point_lost_while_frames_arrive_holds_and_applies_nothing():
    verdict = _judge(10 * S - 10_000_000, 7 * S, usable=0)
    assert verdict.state == on_air.HOLDING and not verdict.show
    assert verdict.since_ns == 7 * S
    assert "every body point stale or lost" in verdict.line(10 * S)
    never = _judge(10 * S - 10_000_000, None, usable=0)
    assert never.state == on_air.NO_SIGNAL and not never.show
    assert "every body point stale or lost" in never.line(10 * S)


def test_an_error_is_its_own_state():
    verdict = on_air.OnAir.error("no armature named 'Lucy' in this file")
    assert verdict.state == on_air.ERROR and not verdict.show
    assert verdict.line(0) == "error: no armature named 'Lucy' in this file"


def test_capture_to_shown_is_the_median_and_p95_of_the_last_second_bounded():
    window = on_air.ShownLatency(size=64)
    assert window.last_second(5 * S) == (None, None, 0)
    for k in range(200):  # 200 shows over 2 s; only the last second's count, and 64 kept
        window.add(3 * S + k * 10_000_000, (60 + k % 5) * 1_000_000)
    median, p95, count = window.last_second(5 * S - 1)
    assert count == 64 and len(window) == 64
    assert median == pytest.approx(62.0) and p95 == pytest.approx(64.0)
    assert window.last_second(7 * S) == (None, None, 0)  # nothing shown in the last second


def _frame(camera=True, strain=True, lost=()):
    frame = make_frame(1, 5 * S)
    frame.status[list(lost)] = wire.STATUS_LOST
    if not camera:
        frame.camera = None
    if not strain:
        frame.strain_status = wire.STATUS_ABSENT
    return frame


def _health(frame, arrival_ns):
    health = Health()
    health.update(frame, arrival_ns)
    return health.summary(arrival_ns + 10_000_000, STALE, LOST)


def test_the_devices_lines_count_body_points_and_name_camera_and_strain():
    frame = _frame(lost=(0, 3))
    points, _ages, strain, camera = _health(frame, 5 * S)
    lines = on_air.device_lines(points, strain, camera, frame, None, None)
    assert [line.device for line in lines[:3]] == ["body points", "camera", "strain"]
    assert lines[0].text == "body points: 5 live, 0 stale, 2 lost (lost: waist, hand.L)"
    assert lines[0].state == "lost"
    assert lines[1].text == "camera: ok" and lines[2].text == "strain: ok"
    assert lines[3].text == "bridge: no status received (frame port + 1)"


def test_every_further_performer_has_its_own_body_line_after_the_first():
    frame = _frame(lost=(0, 3))
    points, _ages, strain, camera = _health(frame, 5 * S)
    others = (("Ben (performer 1)", ("ok",) * 6 + ("lost",)),)
    lines = on_air.device_lines(points, strain, camera, frame, None, None, others)
    assert [line.device for line in lines[:4]] == [
        "body points",
        "Ben (performer 1) body points",
        "camera",
        "strain",
    ]
    assert lines[1].text == "Ben (performer 1) body points: 6 live, 0 stale, 1 lost (lost: foot.R)"
    assert lines[1].state == "lost"


def test_a_camera_or_strain_the_stream_never_carried_is_said_so_not_called_lost():
    frame = _frame(camera=False, strain=False)
    points, _ages, strain, camera = _health(frame, 5 * S)
    lines = on_air.device_lines(points, strain, camera, frame, None, None)
    assert lines[1].text == "camera: not on the stream" and lines[1].state == "none"
    assert lines[2].text == "strain: not on the stream"


def test_the_bridges_own_device_status_is_shown_and_its_silence_named():
    frame = _frame()
    points, _ages, strain, camera = _health(frame, 5 * S)
    status = {
        "format": "lucy-live.bridge-status",
        "devices": [
            {
                "name": "suit",
                "kind": "fastrak",
                "connected": True,
                "records": 1200,
                "errors": 2,
                "rejected": 1,
                "last_error": "",
            },
            {
                "name": "camera",
                "kind": "freed",
                "connected": False,
                "records": 0,
                "errors": 0,
                "last_error": "could not open /dev/ttyUSB1: no such file",
            },
        ],
    }
    lines = on_air.device_lines(points, strain, camera, frame, status, 0.4)
    bridge = [line for line in lines if line.device.startswith("bridge")]
    assert bridge[0].text == "bridge suit (fastrak): connected, 1200 records, 2 errors, 1 rejected"
    assert bridge[0].state == "ok"
    assert bridge[1].text == (
        "bridge camera (freed): disconnected: could not open /dev/ttyUSB1: no such file"
    )
    assert bridge[1].state == "lost"
    old = on_air.device_lines(points, strain, camera, frame, status, 4.0)
    assert old[3].text == "bridge: no status for 4.0 s (is the bridge running?)"
    assert old[3].state == "lost" and "last heard 4.0 s ago" in old[4].text


def test_a_forged_bridge_status_is_bounded_and_never_raises():
    frame = _frame()
    points, _ages, strain, camera = _health(frame, 5 * S)
    status = {
        "devices": [{"name": "x" * 10_000, "kind": 3, "connected": "yes", "records": "many"}] * 500
        + ["not a device", None],
    }
    lines = on_air.device_lines(points, strain, camera, frame, status, 0.1)
    bridge = [line for line in lines if line.device.startswith("bridge")]
    assert len(bridge) == on_air.MAX_BRIDGE_DEVICES + 1  # and one line says how many more
    assert bridge[-1].text == f"bridge: {500 + 2 - on_air.MAX_BRIDGE_DEVICES} more devices"
    assert all(len(line.text) <= on_air.MAX_LINE_CHARS for line in lines)
    assert json.dumps([line.text for line in lines])  # plain strings


def test_the_summary_carries_state_devices_and_latency_as_plain_data():
    frame = _frame()
    points, _ages, strain, camera = _health(frame, 5 * S)
    verdict = _judge(10 * S - 5_000_000, 10 * S - 6_000_000)
    window = on_air.ShownLatency()
    for k in range(30):
        window.add(10 * S - k * 20_000_000, 70_000_000)
    summary = on_air.summary(
        verdict, on_air.device_lines(points, strain, camera, frame, None, None), window, 10 * S
    )
    assert summary["on_air"] == "live"
    assert summary["capture_to_shown_ms"] == {"median": 70.0, "p95": 70.0, "shown": 30}
    assert summary["devices"][0] == {
        "device": "body points",
        "state": "ok",
        "text": "body points: 7 live, 0 stale, 0 lost",
    }
    assert np.isfinite(summary["capture_to_shown_ms"]["median"])
