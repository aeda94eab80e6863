"""The running bridge's take header and event reporting (no devices started)."""

from __future__ import annotations

from lucy_live.bridge import config
from lucy_live.bridge.runtime import Bridge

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
