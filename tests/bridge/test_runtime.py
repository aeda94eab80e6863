"""The running bridge's take header and event reporting (no devices started)."""

from __future__ import annotations

import socket

from lucy_live.bridge import config
from lucy_live.bridge.runtime import Bridge


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_the_camera_operator_is_not_stored_among_the_performers():
    # The issue: a take of sim://clap with sim://camera did not bake without --profile,
    # the camera's calibration being the first "performer" the bake found.
    studio = config.loads(
        f"""
[output]
port = {_free_port()}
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
