"""The embedded studio of two performers (``bridge/studios/two-performers.toml``), run as
users run it: ``lucy-bridge run --emulate --record`` in its own process, the camera's
emulator on a real UDP socket, frames received over UDP and the take read back."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from lucy_live.bridge import config
from lucy_live.bridge.motion import open_motion
from lucy_live.common import take, wire
from lucy_live.common.body import BODY_POINTS

from ..conftest import REPO
from ..ports import free_udp_port

STUDIO = REPO / "bridge" / "studios" / "two-performers.toml"


def test_the_embedded_studio_of_two_performers_loads():
    studio = config.load(STUDIO)
    assert [(p.id, p.name) for p in studio.performers] == [(0, "anna"), (1, "ben")]
    assert [(d.name, d.performer) for d in studio.devices] == [
        ("sim-anna", 0),
        ("sim-ben", 1),
        ("camera", None),  # the studio's
    ]
    assert studio.clock == "sim-anna" and studio.devices[2].emulate["to"] == "127.0.0.1:40000"
    assert studio.address == "127.0.0.1" and studio.port == wire.DEFAULT_PORT


@pytest.fixture(scope="module")
def two_performers(tmp_path_factory):
    """Two seconds of the studio: ``(frames received, the take)``. Its frame port and
    camera port are free ones (the file's are the defaults, 47474 and 40000)."""
    folder = tmp_path_factory.mktemp("two")
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(0.1)
    port = receiver.getsockname()[1]
    text = STUDIO.read_text().replace("port = 47474", f"port = {port}")
    (folder / "studio.toml").write_text(text.replace(":40000", f":{free_udp_port()}"))
    bridge = subprocess.Popen(
        [
            *(sys.executable, "-m", "lucy_live.bridge", "run"),
            *("--config", str(folder / "studio.toml"), "--emulate"),
            *("--record", str(folder / "two.take"), "--seconds", "2"),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    datagrams = []
    deadline = time.monotonic() + 60
    try:
        while bridge.poll() is None and time.monotonic() < deadline:
            try:
                datagrams.append(receiver.recv(2048))
            except TimeoutError:
                continue
        out, err = bridge.communicate(timeout=30)
    finally:
        if bridge.poll() is None:
            bridge.kill()
        receiver.close()
    assert bridge.returncode == 0, err + out
    assert "3 device(s), 2 performers" in err
    return [wire.decode(d) for d in datagrams], take.load(folder / "two.take")


def test_both_performers_frames_arrive_tagged_with_one_timecode_a_cycle(two_performers):
    frames, recorded = two_performers
    # Every datagram sent is in the take; the receiver got them all (loopback, 2 s).
    assert [f.sequence for f in frames] == [f.sequence for f in recorded.frames]
    assert len(frames) >= 2 * 100  # two seconds at 60 cycles/s, two frames each
    assert [f.sequence for f in frames] == list(range(len(frames)))
    assert [f.performer for f in frames] == [0, 1] * (len(frames) // 2)
    for anna, ben in zip(frames[::2], frames[1::2], strict=True):
        assert ben.capture_time_ns == anna.capture_time_ns
        assert ben.studio_time_ns == anna.studio_time_ns is not None
        assert ben.timecode == anna.timecode and str(anna.timecode.rate) == "60"
        assert ben.camera == anna.camera
    cycles = frames[::2]
    # A label per 60 Hz cycle, in order. (Not every cycle its own: on a loaded machine the
    # bridge's cycles run late and several fall in one frame; a CI run saw 95 of 125.)
    counts = [f.timecode.frame for f in cycles]
    assert counts == sorted(counts) and len(set(counts)) > 0.5 * len(cycles)
    # The camera's emulator reached the bridge: both performers' frames carry it.
    assert frames[-1].camera.status == frames[-2].camera.status == wire.STATUS_OK
    # Two bodies: anna's calisthenics at 1.70 m, ben's clap at 1.85 m (his head higher).
    anna, ben = frames[-2], frames[-1]
    assert (anna.status == wire.STATUS_OK).all() and (ben.status == wire.STATUS_OK).all()
    head = BODY_POINTS.index("head")
    heights = [np.median([f.positions[head][2] for f in frames[p::2]]) for p in (0, 1)]
    assert heights[1] - heights[0] > 0.05


def test_the_take_header_names_both_performers_with_their_profiles(two_performers):
    _, recorded = two_performers
    header = recorded.header
    cast = header["cast"]
    assert [(c["id"], c["name"], c["devices"]) for c in cast] == [
        (0, "anna", ["sim-anna"]),
        (1, "ben", ["sim-ben"]),
    ]
    studio = config.load(STUDIO)
    for entry, device in zip(cast, studio.devices[:2], strict=True):
        assert entry["profile"] == open_motion(device.url).calibration()
    assert [c["profile"]["height"] for c in cast] == pytest.approx([1.70, 1.85])
    # The camera is the studio's emulated head: in "emulation", in no performer's devices.
    assert set(header["emulation"]) == {"camera"}
    assert header["performers"] == {c["devices"][0]: c["profile"] for c in cast}
