"""The running bridge's take header and event reporting (no devices started), and a
frame per performer each cycle (devices delivered to by hand)."""

from __future__ import annotations

import json
import socket
import time

import numpy as np

from lucy_live.bridge import config
from lucy_live.bridge.runtime import Bridge
from lucy_live.common import wire
from lucy_live.common.timecode import Timecode

from ..ports import free_udp_port, listening_monitor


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
    monitor, port = listening_monitor()  # port and port + 1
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


# --- several performers on one stream ---------------------------------------------------

ANNA = "sim://calisthenics?height=1.62&seed=1"
BEN = "sim://clap?height=1.85&seed=2"
CAMERA = "sim://camera?seed=3"


def _cast_studio(port: int, anna: str = ANNA) -> config.StudioConfig:
    return config.loads(
        f'[output]\nport = {port}\nclock = "anna-sim"\n'
        '[[performer]]\nname = "anna"\n[[performer]]\nname = "ben"\n'
        f'[[device]]\nname = "camera"\nurl = "{CAMERA}"\n'
        f'[[device]]\nname = "ben-sim"\nurl = "{BEN}"\nperformer = "ben"\n'
        f'[[device]]\nname = "anna-sim"\nurl = "{anna}"\n',
        "cast.toml",
    )


def test_each_cycle_makes_a_frame_per_performer_with_its_own_sequence_number(tmp_path):
    from lucy_live.bridge.motion import open_motion
    from lucy_live.common import take

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(5)
        studio = _cast_studio(receiver.getsockname()[1])
        bridge = Bridge(studio, status_port=0, take_path=tmp_path / "cast.take")
        try:
            for runner in bridge.runners:
                runner.reader.connect()
            for _ in range(3):  # the camera and ben read, then anna's cycle (the clock)
                for runner in bridge.runners:
                    runner.deliver(runner.reader.read(), time.monotonic_ns())
        finally:
            bridge.stop()
        datagrams = [receiver.recv(2048) for _ in range(6)]
    frames = [wire.decode(d) for d in datagrams]
    assert [f.performer for f in frames] == [0, 1, 0, 1, 0, 1]
    assert [f.sequence for f in frames] == [0, 1, 2, 3, 4, 5]  # one count for the stream
    assert bridge.frames == 6 and bridge.status()["frames"] == 6
    for anna, ben in zip(frames[::2], frames[1::2], strict=True):
        # One cycle: one capture instant, studio time and timecode, the studio's camera.
        assert ben.capture_time_ns == anna.capture_time_ns
        assert ben.studio_time_ns == anna.studio_time_ns is not None
        assert ben.timecode == anna.timecode is not None
        assert ben.camera == anna.camera and anna.camera.status == wire.STATUS_OK
    # Each frame is its own performer's body: anna's cycle k is her sample k, ben's his.
    times = np.arange(3) / 60.0
    for url, own in ((ANNA, frames[::2]), (BEN, frames[1::2])):
        truth = open_motion(url).sample(times).positions
        got = np.array([f.positions for f in own])
        assert np.abs(got - truth).max() < 1e-6  # float32 on the wire
    assert np.abs(frames[0].positions - frames[1].positions).max() > 0.05
    # The take holds the same datagrams, and its header the cast.
    recorded = take.load(tmp_path / "cast.take")
    assert recorded.datagrams == datagrams
    cast = recorded.header["cast"]
    assert [(c["id"], c["name"], c["devices"]) for c in cast] == [
        (0, "anna", ["anna-sim"]),
        (1, "ben", ["ben-sim"]),
    ]
    assert cast[0]["profile"] == open_motion(ANNA).calibration()
    assert cast[1]["profile"] == recorded.header["performers"]["ben-sim"]
    assert cast[0]["profile"]["height"] != cast[1]["profile"]["height"]


def test_a_device_lost_marks_only_its_own_performers_points():
    studio = _cast_studio(free_udp_port())
    bridge = Bridge(studio, status_port=0, publish_live=False)
    frames = []
    bridge.on_frame.append(frames.append)
    try:
        for runner in bridge.runners:
            runner.reader.connect()
            runner.deliver(runner.reader.read(), time.monotonic_ns())
        ben = next(r for r in bridge.runners if r.device.name == "ben-sim")
        ben.mark_lost()
        bridge.emit(time.monotonic_ns())
        # A non-finite value ben's assembler refuses is counted with anna's in the status.
        bridge.assemblers[1].update_strain(range(9), [float("nan")] * 9, 1)
        refused = bridge.status()["refused"]
    finally:
        bridge.stop()
    anna, ben = frames[-2:]
    assert (anna.status == wire.STATUS_OK).all()
    assert (ben.status == wire.STATUS_LOST).all()
    assert refused == {"non-finite strain": 1}


def test_the_cast_in_header_and_status_for_real_devices_and_one_performer():
    # A performer on real devices has no profile; a studio of one has a cast of one.
    studio = config.loads(
        f"[output]\nport = {free_udp_port()}\n"
        '[[performer]]\nname = "anna"\n[[performer]]\nname = "ben"\n'
        '[[device]]\nname = "flock"\nurl = "flock:///dev/null-flock?birds=1"\n'
        'points = { 1 = "head" }\n'
        '[[device]]\nname = "gloves"\nurl = "glove5dt:///dev/null-glove"\n'
        f'[[device]]\nname = "ben-sim"\nurl = "{BEN}"\nperformer = "ben"\n'
        f'[[device]]\nname = "camera"\nurl = "freed+udp://127.0.0.1:{free_udp_port()}"\n'
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    try:
        header, status = bridge.take_header(), bridge.status()
    finally:
        bridge.stop()
    assert header["cast"] == status["cast"]
    anna, ben = header["cast"]
    assert anna == {"id": 0, "name": "anna", "devices": ["flock", "gloves"], "profile": None}
    assert (
        ben["devices"] == ["ben-sim"] and ben["profile"]["format"] == "lucy-live.performer-profile"
    )
    assert list(header["performers"]) == ["ben-sim"]  # as before the cast
    one = config.loads(
        f'[output]\nport = {free_udp_port()}\n[[device]]\nname = "p"\nurl = "{BEN}"\n'
    )
    bridge = Bridge(one, status_port=0, publish_live=False)
    try:
        header = bridge.take_header()
    finally:
        bridge.stop()
    assert header["cast"] == [
        {"id": 0, "name": "performer", "devices": ["p"], "profile": header["performers"]["p"]}
    ]


def test_the_monitor_shows_the_cast_and_each_performers_points():
    monitor, port = listening_monitor()  # port and port + 1
    bridge = Bridge(_cast_studio(port))
    try:
        ben = next(r for r in bridge.runners if r.device.name == "ben-sim")
        ben.reader.connect()
        ben.deliver(ben.reader.read(), time.monotonic_ns())  # anna has not been seen
        bridge.emit(time.monotonic_ns())
        bridge.send_status()
        deadline = time.monotonic() + 20
        while monitor.status is None or len(monitor.last_by_performer) < 2:
            assert time.monotonic() < deadline
            monitor.poll(0.05)
        line = monitor.report_line()
    finally:
        bridge.stop()
        monitor.close()
    assert "points 0[xxxxxxx] 1[ooooooo]" in line
    assert "cast 0 anna, 1 ben" in line
