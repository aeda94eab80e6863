"""The bridge recording on a full disk (issue 21): the device and clock threads died with
tracebacks, output stopped and ``--seconds 6`` never ended. A recording that cannot
write must say so at once, keep streaming live, keep what it wrote readable, and end on
time with a non-zero exit.

The full disk is real, without root: the recorder runs with ``RLIMIT_FSIZE`` lowered (as
``ulimit -f`` does), so the kernel refuses its writes past that size exactly as a full
filesystem refuses them, with ``EFBIG`` instead of ``ENOSPC`` (Python ignores the
``SIGXFSZ`` that comes with it, so the write fails with an ``OSError``). A small tmpfs
would need root; ``/dev/full`` cannot be a take, which is never written over.
"""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lucy_live.common import take, wire

from ..ports import free_udp_port, listening_monitor

REPO = Path(__file__).resolve().parents[2]
FILE_LIMIT = 48 * 1024  # bytes: the header and about a second of frames


def _limited(limit: int):
    def apply() -> None:
        _, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))

    return apply


def _record_on_a_full_disk(tmp_path: Path, seconds: float, *extra: str):
    port = free_udp_port()
    studio = tmp_path / "studio.toml"
    studio.write_text(
        f'[output]\nport = {port}\nrate_hz = 50\n[[device]]\nname = "sim"\n'
        'url = "sim://clap?seed=3"\n'
    )
    out = tmp_path / "full.take"
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", port))
    receiver.settimeout(0.2)
    command = ["record", "--config", str(studio), "--out", str(out), "--seconds", str(seconds)]
    started = time.monotonic()
    process = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *command, *extra],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_limited(FILE_LIMIT),
    )
    received = 0
    try:
        while process.poll() is None and time.monotonic() - started < seconds + 30:
            try:
                receiver.recv(65536)
                received += 1
            except TimeoutError:
                pass
    finally:
        receiver.close()
        if process.poll() is None:
            process.kill()
    _, err = process.communicate(timeout=10)
    return process.returncode, err, time.monotonic() - started, received, out


def test_a_recording_on_a_full_disk_says_so_streams_on_and_ends_on_time(tmp_path):
    seconds = 4.0
    code, err, took, received, out = _record_on_a_full_disk(tmp_path, seconds)
    assert "Traceback" not in err, err
    assert took < seconds + 10, (took, err)  # before: killed at the deadline, still running
    assert code == 1, err
    lines = err.splitlines()
    failed = [line for line in lines if "cannot write the take" in line]
    assert len(failed) == 1, err  # said once, naming the take and the system's reason
    assert str(out) in failed[0] and "File too large" in failed[0], failed[0]
    summary = next(i for i, line in enumerate(lines) if line.endswith(" frames"))
    assert lines.index(failed[0]) < summary  # said at once, not only at the end
    # Live output went on for the whole run: about 50 frames a second.
    assert received >= 50 * seconds * 0.8, (received, err)
    # What was written stays a take: header and frames read back; at most a torn record.
    loaded = take.load(out)
    assert out.stat().st_size <= FILE_LIMIT
    assert 0 < len(loaded.frames) < received
    assert loaded.report.corrupt_records == 0 and loaded.report.bad_frames == 0
    wire.decode(loaded.datagrams[-1])


def test_a_take_whose_header_cannot_be_written_is_refused_in_one_line(tmp_path):
    # A disk already full: nothing starts, one line, exit 2.
    port = free_udp_port()
    studio = tmp_path / "studio.toml"
    studio.write_text(f'[output]\nport = {port}\n[[device]]\nname = "sim"\nurl = "sim://clap"\n')
    out = tmp_path / "full.take"
    command = ["record", "--config", str(studio), "--out", str(out), "--seconds", "2"]
    process = subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", *command],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        preexec_fn=_limited(64),
        timeout=60,
    )
    assert process.returncode == 2, process.stderr
    (line,) = process.stderr.strip().splitlines()
    assert str(out) in line and "cannot write the take's header" in line
    assert "File too large" in line and not out.exists()


@pytest.mark.parametrize("quiet", [False, True])
def test_the_writer_stops_at_the_first_failed_write_and_closes_cleanly(tmp_path, quiet):
    # TakeWriter itself, in a process of its own with the limit: the failed write raises
    # a TakeError naming the take, every later one the same error at once, and close()
    # never raises.
    path = tmp_path / "w.take"
    script = f"""
import numpy as np
from lucy_live.common import wire
from lucy_live.common.body import POINT_COUNT
from lucy_live.common.take import TakeError, TakeWriter
datagram = wire.encode(wire.Frame(status=np.zeros(POINT_COUNT, np.uint8)))
writer = TakeWriter({str(path)!r}, {{"studio": {{}}}})
errors = []
for i in range(4000):
    try:
        writer.append_frame(datagram) if {not quiet} else writer.append_event({{"i": i}})
    except TakeError as error:
        assert isinstance(error, OSError)  # as the failed write was, for who catches that
        errors.append(str(error))
writer.close()
writer.close()
print(len(errors), len(set(errors)), writer.frames, sep="\\n")
print(errors[0])
print(writer.failed)
"""
    result = subprocess.run(
        [sys.executable, "-c", script],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        preexec_fn=_limited(16 * 1024),
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    count, distinct, frames, first, failed = result.stdout.strip().splitlines()
    assert int(count) > 3000 and distinct == "1"
    assert str(path) in first and "cannot write the take" in first
    assert failed == first
    loaded = take.load(path)
    assert len(loaded.frames if not quiet else loaded.events) > 0
    assert int(frames) == len(loaded.frames)  # every frame it counted is in the take


def test_monitor_shows_that_the_bridge_s_take_stopped():
    """The bridge's status carries ``take_error`` once its take cannot be written: the
    monitor says so on its line (escaped, bounded), beside the devices still streaming."""
    import json
    import socket
    import time

    from lucy_live.bridge.monitor import STATUS_FORMAT

    monitor, port = listening_monitor()  # port and port + 1
    status = {
        "format": STATUS_FORMAT,
        "latency_median_us": 120,
        "devices": [{"name": "flock", "connected": True, "records": 10, "errors": 0}],
        "take_error": "/takes/t.take: cannot write the take: No space left on device\x1b[2J",
    }
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sender.sendto(json.dumps(status).encode(), ("127.0.0.1", port + 1))
        deadline = time.monotonic() + 10
        while monitor.status is None:
            assert time.monotonic() < deadline
            monitor.poll(0.05)
        line = monitor.report_line()
    finally:
        sender.close()
        monitor.close()
    assert "TAKE FAILED: /takes/t.take: cannot write the take: No space left on device" in line
    assert "\x1b" not in line and "flock: up" in line
