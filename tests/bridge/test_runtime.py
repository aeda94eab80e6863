"""The running bridge's take header and event reporting (no devices started)."""

from __future__ import annotations

import json
import socket
import time

from lucy_live.bridge import config
from lucy_live.bridge.runtime import Bridge
from lucy_live.common.timecode import Timecode

from ..ports import free_udp_port


def test_the_camera_operator_is_not_stored_among_the_performers():
    # The issue: a take of sim://clap with sim://camera did not bake without --profile,
    # the camera's calibration being the first "performer" the bake found.
    studio = config.loads(
        f"""
[output]
port = {free_udp_port()}
[[device]]
name = "camera"
url = "sim://camera?speed=max"
[[device]]
name = "performer"
url = "sim://clap?speed=max"
"""
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    try:
        header = bridge.take_header()
    finally:
        bridge.stop()
    assert list(header["performers"]) == ["performer"]
    assert header["performers"]["performer"]["format"] == "lucy-live.performer-profile"
    assert header["cameras"]["camera"]["kind"] == "camera"


def test_frames_go_out_in_capture_time_order_only():
    # The issue: a FreeD datagram of 2,068 messages became 2,068 frames with equal or
    # backward capture times. However frames come to be asked for, none goes out with a
    # capture time that is not after the previous frame's.
    studio = config.loads(
        f'[output]\nport = {free_udp_port()}\n[[device]]\nname = "p"\nurl = "sim://clap"\n'
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    frames = []
    bridge.on_frame.append(frames.append)
    late = 10_000_000
    try:
        for capture_ns in (late, late, late):  # three cycles of one read: three frames
            bridge.emit(capture_ns)
        bridge.emit(late + 1, from_clock=False)  # a fallback frame stamped too early
        bridge.emit(late - 2_000_000)  # backward by more than a burst
        bridge.emit(late + 3_000_000)
    finally:
        bridge.stop()
    assert [f.capture_time_ns for f in frames] == [late, late + 1, late + 2, late + 3_000_000]
    assert bridge.out_of_order == 2
    assert bridge.status()["out_of_order"] == 2


def test_asking_for_the_calibration_does_not_restart_a_streaming_performance():
    # The issue: the first status datagram (half a second in) asked for the performers'
    # calibrations by reconnecting the running reader, which restarted the performance
    # from its first frame: a live sim://calibration held its reference pose 0.5 s longer
    # than it does, and the calibration wizard captured two steps from that one hold.
    studio = config.loads(
        f'[output]\nport = {free_udp_port()}\n[[device]]\nname = "p"\n'
        'url = "sim://calibration?speed=max"\n'
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    reader = bridge.runners[0].reader
    try:
        reader.connect()
        times = [reader.read()[0][0] for _ in range(5)]
        assert bridge.status()["performers"]["p"]["format"] == "lucy-live.performer-profile"
        times += [reader.read()[0][0] for _ in range(3)]
    finally:
        bridge.stop()
    assert times == [k / 60.0 for k in range(8)]


def test_the_status_datagram_carries_the_studio_clock():
    studio = config.loads(
        f"[output]\nport = {free_udp_port()}\n"
        '[timecode]\nrate = "59.94df"\nsource = "free-run"\nstart = "07:00:00;00"\n'
        '[[device]]\nname = "p"\nurl = "sim://clap"\n'
    )
    status_port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as listener:
        listener.bind(("127.0.0.1", status_port))
        listener.settimeout(5)
        bridge = Bridge(studio, status_port=status_port, publish_live=False)
        try:
            bridge.send_status()
            before = json.loads(listener.recv(65535))["timecode"]
            bridge.emit(bridge.virtual_epoch_ns + 10**9)  # one second into the free run
            bridge.send_status()
            after = json.loads(listener.recv(65535))["timecode"]
        finally:
            bridge.stop()
    assert before["rate"] == "59.94df" and before["source"] == "free-run"
    assert before["current"].startswith("07:00:0")  # the clock now, before any frame
    # The frame clock receivers lock to (added with the grid: the assertion above it is
    # unchanged): free run, the start timecode's frame where the bridge started.
    grid = after.pop("grid")
    assert after == {"rate": "59.94df", "source": "free-run", "current": "07:00:00;59"}
    start = Timecode.parse("07:00:00;00", "59.94df")
    assert grid == {**bridge.studio_clock.grid().to_dict(), "anchor_frame": start.frame}
    assert grid["rate"] == "59.94df"


def test_the_take_header_holds_the_timecode_rate_and_source(tmp_path):
    studio = config.loads(
        f'[output]\nport = {free_udp_port()}\nrate_hz = 25\n[[device]]\nname = "p"\nurl = "sim://clap"\n'
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    try:
        header = bridge.take_header()
    finally:
        bridge.stop()
    assert header["timecode"] == {"rate": "25", "source": "time-of-day", "start": None}


def test_the_monitor_shows_the_studio_clock():
    from lucy_live.bridge.monitor import Monitor

    port = free_udp_port()
    while True:  # the monitor needs port and port + 1
        try:
            monitor = Monitor("127.0.0.1", port)
            break
        except OSError:
            port = free_udp_port()
    studio = config.loads(
        f"[output]\nport = {port}\n"
        '[timecode]\nrate = "24"\nsource = "free-run"\nstart = "03:00:00:00"\n'
        '[[device]]\nname = "p"\nurl = "sim://clap"\n'
    )
    bridge = Bridge(studio, publish_live=False)
    try:
        bridge.emit(bridge.virtual_epoch_ns + 10**9 // 2)
        bridge.send_status()
        deadline = time.monotonic() + 20
        while monitor.status is None:
            assert time.monotonic() < deadline
            monitor.poll(0.05)
        line = monitor.report_line()
    finally:
        bridge.stop()
        monitor.close()
    assert "tc 03:00:00:12 24 free-run" in line
