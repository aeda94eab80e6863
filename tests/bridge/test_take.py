"""Take files: round trip, torn tails at every byte, corrupt records, and kill -9."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from lucy_live.bridge import take, wire


def datagram(sequence: int) -> bytes:
    frame = wire.Frame(sequence=sequence, capture_time_ns=sequence * 8_333_333)
    frame.status[:3] = wire.STATUS_OK
    frame.positions[0] = (sequence / 100.0, 0.0, 1.0)
    return wire.encode(frame)


def write_take(path, count: int) -> None:
    with take.TakeWriter(path, {"studio": {"output": {"rate_hz": 120}}}) as writer:
        writer.append_event({"event": "start"})
        for sequence in range(count):
            writer.append_frame(datagram(sequence))


def test_round_trip(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 50)
    loaded = take.load(path)
    assert loaded.header["format"] == "lucy-live.take" and loaded.header["version"] == 1
    assert loaded.header["studio"]["output"]["rate_hz"] == 120
    assert [f.sequence for f in loaded.frames] == list(range(50))
    assert loaded.events == [{"event": "start"}]
    assert loaded.report.truncated_bytes == 0 and loaded.report.corrupt_records == 0


def test_existing_take_is_never_overwritten(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 1)
    with pytest.raises(FileExistsError):
        take.TakeWriter(path, {})


def test_every_torn_tail_keeps_every_complete_frame(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 6)
    data = path.read_bytes()
    record_size = len(take._record(take.KIND_FRAME, datagram(0)))
    frames_start = len(data) - 6 * record_size
    cut_path = tmp_path / "cut.take"
    for cut in range(frames_start, len(data) + 1):
        cut_path.write_bytes(data[:cut])
        loaded = take.load(cut_path)
        complete = (cut - frames_start) // record_size
        assert len(loaded.frames) == complete, cut
        assert loaded.report.truncated_bytes == (cut - frames_start) % record_size


def test_corrupt_record_in_the_middle_is_skipped_and_counted(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 10)
    data = bytearray(path.read_bytes())
    record_size = len(take._record(take.KIND_FRAME, datagram(0)))
    fifth = len(data) - 5 * record_size
    data[fifth + 20] ^= 0xFF
    path.write_bytes(bytes(data))
    loaded = take.load(path)
    assert [f.sequence for f in loaded.frames] == [0, 1, 2, 3, 4, 6, 7, 8, 9]
    assert loaded.report.corrupt_records == 1


def test_not_a_take_names_the_file_and_bytes(tmp_path):
    path = tmp_path / "x.take"
    path.write_bytes(b"RIFF1234abcd")
    with pytest.raises(take.TakeError, match=r"x\.take: bytes 0-7 are b'RIFF1234'"):
        take.load(path)


def test_take_survives_kill_9_mid_recording(tmp_path):
    path = tmp_path / "killed.take"
    ready = tmp_path / "ready"
    script = textwrap.dedent(
        f"""
        import sys, pathlib
        sys.path.insert(0, {str(os.getcwd())!r})
        from lucy_live.bridge import take, wire
        writer = take.TakeWriter({str(path)!r}, {{"studio": {{}}}})
        sequence = 0
        while True:
            frame = wire.Frame(sequence=sequence, capture_time_ns=sequence)
            frame.status[:] = wire.STATUS_OK
            writer.append_frame(wire.encode(frame))
            sequence += 1
            if sequence == 200:
                pathlib.Path({str(ready)!r}).write_text("go")
        """
    )
    process = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 20
        while not ready.exists():
            assert process.poll() is None, "the recorder died on its own"
            assert time.monotonic() < deadline, "the recorder never got going"
            time.sleep(0.01)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    assert process.returncode == -signal.SIGKILL
    loaded = take.load(path)
    sequences = [f.sequence for f in loaded.frames]
    assert len(sequences) >= 200
    assert sequences == list(range(len(sequences)))
    assert loaded.report.corrupt_records == 0
