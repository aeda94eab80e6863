"""Helpers for the live receiver tests: frames made with the real wire encoder, a
plain UDP sender on loopback, waiting for the receiver thread, and the real bridge as a
subprocess (``python -m lucy_live.bridge ...``)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lucy_live.common import wire

LOOPBACK = "127.0.0.1"
FRAME_SPACING_NS = 10_000_000  # 100 frames/s of capture time
SEND_DELAY_NS = 1_000_000
WAIT_S = 20.0  # generous: a loaded CI machine must not fail a correct receiver


def make_frame(sequence: int, capture_time_ns: int, *, x: float = 0.0) -> wire.Frame:
    """A frame with every point ok at position (x, point index, 1) and the camera."""
    frame = wire.Frame(sequence=sequence, capture_time_ns=capture_time_ns)
    frame.status[:] = wire.STATUS_OK
    frame.positions[:, 0] = x
    frame.positions[:, 1] = np.arange(7)
    frame.positions[:, 2] = 1.0
    frame.strain = np.full(9, 0.5, dtype=np.float32)
    frame.strain_status = wire.STATUS_OK
    frame.camera = wire.CameraState(camera_id=1, pan=x, zoom=1000, focus=2000)
    # Sent just after capture, as the bridge does: a resent frame is the same bytes, and a
    # late one carries the older send time it had when the bridge sent it.
    frame.sent_time_ns = capture_time_ns + SEND_DELAY_NS
    return frame


class Sender:
    """A plain UDP socket on loopback that sends datagrams to one port."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, datagram: bytes) -> None:
        self.socket.sendto(datagram, (LOOPBACK, self.port))

    def send_frame(self, sequence: int, base_ns: int, **kw) -> bytes:
        """Send the frame numbered ``sequence`` (capture time base + sequence spacings)."""
        datagram = wire.encode(make_frame(sequence, base_ns + sequence * FRAME_SPACING_NS, **kw))
        self.send(datagram)
        return datagram

    def close(self) -> None:
        self.socket.close()


def wait_for(predicate, what: str, seconds: float = WAIT_S):
    """Poll ``predicate`` until it returns something true; fail naming ``what``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        result = predicate()
        if result:
            return result
        time.sleep(0.005)
    pytest.fail(f"gave up after {seconds} s waiting for {what}")


def studio_config(tmp_path: Path, port: int, *, speed: str = "1") -> Path:
    """A studio of the virtual performer and the virtual camera operator, frames to
    127.0.0.1:``port`` (the bridge's status datagrams go to ``port`` + 1)."""
    path = tmp_path / "studio.toml"
    path.write_text(
        f"""[output]
address = "{LOOPBACK}"
port = {port}
[[device]]
name = "performer"
url = "sim://calisthenics?height=1.70&seed=1&speed={speed}"
[[device]]
name = "camera"
url = "sim://camera?seed=1&speed={speed}"
""",
        encoding="utf-8",
    )
    return path


def start_bridge(*args: str) -> subprocess.Popen:
    """The real bridge, ``python -m lucy_live.bridge ARGS``, as a subprocess."""
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish_bridge(process: subprocess.Popen, timeout_s: float = 120) -> str:
    """Wait for the bridge to exit 0; returns its standard error."""
    try:
        out, err = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        pytest.fail(f"bridge did not finish in {timeout_s} s:\n{err}")
    assert process.returncode == 0, f"bridge exited {process.returncode}:\n{out}\n{err}"
    return err
