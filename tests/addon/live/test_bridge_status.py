"""The bridge's status datagrams as the add-on receives them: a real bridge sends them
to a real socket; the studio clock in them names the add-on's takes."""

from __future__ import annotations

import json
import socket
import time

from lucy_live.addon.live import BridgeStatusListener
from lucy_live.bridge import config
from lucy_live.bridge.runtime import Bridge
from lucy_live.common.timecode import Timecode

from ...ports import free_udp_port
from .helpers import wait_for


def _free_run_bridge(status_port: int) -> Bridge:
    studio = config.loads(
        f"[output]\nport = {free_udp_port()}\n"
        '[timecode]\nrate = "25"\nsource = "free-run"\nstart = "14:00:00:00"\n'
        '[[device]]\nname = "p"\nurl = "sim://clap"\n'
    )
    return Bridge(studio, status_port=status_port, publish_live=False)


def test_the_bridge_s_timecode_now_is_its_newest_frame_s_moved_on_by_the_status_age():
    port = free_udp_port()
    listener = BridgeStatusListener(port).start()
    bridge = _free_run_bridge(port)
    try:
        assert listener.timecode_now() is None  # no status yet
        bridge.emit(bridge.virtual_epoch_ns + 2 * 10**9)  # the frame at 14:00:02:00
        bridge.send_status()
        wait_for(lambda: listener.latest() is not None, "the status datagram")
        arrived = listener.latest()[1]
        start = Timecode.parse("14:00:02:00", "25")
        for pause in (0.0, 0.2):
            time.sleep(pause)
            low = int((time.monotonic() - arrived) * 25)
            now = listener.timecode_now()
            high = int((time.monotonic() - arrived) * 25)
            assert start + low <= now <= start + high, (pause, low, now, high)
        assert now - start >= 5  # moved on by the frames of the pause
    finally:
        bridge.stop()
        listener.stop()


def test_a_status_without_a_timecode_or_with_a_bad_one_gives_none():
    port = free_udp_port()
    listener = BridgeStatusListener(port).start()
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            bad = {"timecode": {"rate": "28", "source": "free-run", "current": "00:00:00:00"}}
            for timecode in ({}, bad):
                before = listener.received
                status = {"format": "lucy-live.bridge-status", **timecode}
                sender.sendto(json.dumps(status).encode(), ("127.0.0.1", port))
                wait_for(lambda b=before: listener.received > b, "the status")
                assert listener.timecode_now() is None
    finally:
        listener.stop()
