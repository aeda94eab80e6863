"""Take files: round trip, torn tails at every byte, corrupt records, and kill -9."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from lucy_live.common import take, wire
from lucy_live.common.timecode import Timecode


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
    with pytest.raises(take.TakeError, match="already exists"):
        take.TakeWriter(path, {})


def test_every_torn_tail_keeps_every_complete_frame(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 6)
    data = path.read_bytes()
    record_size = len(take.encode_record(take.KIND_FRAME, datagram(0)))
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
    record_size = len(take.encode_record(take.KIND_FRAME, datagram(0)))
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
        from lucy_live.common import take, wire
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


def _header_span(data: bytes) -> int:
    """Bytes of the file header, the header record and its copy."""
    offset = take.FILE_HEADER.size
    for _ in range(2):
        (length,) = take.struct.unpack_from("<I", data, offset + 3)
        offset += take.RECORD_HEAD.size + length + take.CRC.size
    return offset


def test_a_one_bit_flip_anywhere_in_the_header_loses_no_frame_and_is_reported(tmp_path):
    # The issue: one flipped bit in the header record made a take of 601 intact frames
    # unreadable ("no header record").
    path = tmp_path / "a.take"
    write_take(path, 601)
    data = path.read_bytes()
    span = _header_span(data)
    rng = np.random.default_rng(601)
    bits = sorted({int(b) for b in rng.integers(0, span * 8, 60)} | {0, 12 * 8, 12 * 8 + 20})
    for bit in bits:
        damaged = bytearray(data)
        damaged[bit // 8] ^= 1 << (bit % 8)
        (tmp_path / "b.take").write_bytes(bytes(damaged))
        loaded = take.load(tmp_path / "b.take")
        assert len(loaded.frames) == 601, bit
        assert loaded.header["studio"]["output"]["rate_hz"] == 120, bit
        report = loaded.report
        assert report.header_damage or report.corrupt_records, bit


def test_header_and_copy_both_lost_recovers_the_frames_and_says_so(tmp_path):
    path = tmp_path / "a.take"
    write_take(path, 601)
    damaged = bytearray(path.read_bytes())
    header_at = take.FILE_HEADER.size
    (length,) = take.struct.unpack_from("<I", damaged, header_at + 3)
    copy_at = header_at + take.RECORD_HEAD.size + length + take.CRC.size
    damaged[header_at + 10] ^= 0x01
    damaged[copy_at + 10] ^= 0x01
    (tmp_path / "b.take").write_bytes(bytes(damaged))
    loaded = take.load(tmp_path / "b.take")
    assert len(loaded.frames) == 601
    assert loaded.header["recovered"] is True and loaded.header["performers"] == {}
    assert "header record lost" in loaded.report.header_damage
    assert loaded.report.corrupt_records == 1  # one damaged run: header and copy


def test_a_file_that_is_not_a_take_is_still_refused(tmp_path):
    path = tmp_path / "x.take"
    path.write_bytes(b"NOTATAKE" + bytes(200))
    with pytest.raises(take.TakeError, match=r"bytes 0-7 are b'NOTATAKE'; expected b'LUCYTAKE'"):
        take.load(path)
    only_header = tmp_path / "y.take"
    only_header.write_bytes(take.FILE_HEADER.pack(take.FILE_MAGIC, 1, 0))
    with pytest.raises(take.TakeError, match="no header record"):
        take.load(only_header)


def test_the_loser_of_two_recorders_racing_for_one_path_gets_a_take_error(tmp_path):
    path = tmp_path / "race.take"
    with take.TakeWriter(path, {}) as winner:
        winner.append_frame(datagram(0))
        with pytest.raises(take.TakeError, match=r"race\.take: already exists \(another recorder"):
            take.TakeWriter(path, {})
    assert len(take.load(path).frames) == 1
    with pytest.raises(take.TakeError, match="cannot create the take"):
        take.TakeWriter(tmp_path / "missing" / "t.take", {})


def test_a_take_file_name_is_its_slate_and_timecode_with_safe_separators():
    df = Timecode.parse("01:00:00;02", "29.97df")
    assert take.take_file_name("take", df) == "take_01-00-00-02.take"
    assert take.take_file_name("Sc12.B_3", Timecode.parse("23:59:59:24", "25")) == (
        "Sc12.B_3_23-59-59-24.take"
    )
    for bad in ("", ".hidden", "a/b", "a b", "x;y", "é", "s" * 65):
        with pytest.raises(take.TakeError, match=r"is not a take name: expected letters, digits"):
            take.take_file_name(bad, df)


def test_a_new_take_path_never_names_an_existing_file(tmp_path):
    tc = Timecode.parse("10:00:00:00", "25")
    first = take.new_take_path(tmp_path, "take", tc)
    assert first == tmp_path / "take_10-00-00-00.take"
    first.write_bytes(b"")
    second = take.new_take_path(tmp_path, "take", tc)
    assert second.name == "take_10-00-00-00_2.take"
    second.write_bytes(b"")
    assert take.new_take_path(tmp_path, "take", tc).name == "take_10-00-00-00_3.take"


def test_the_first_frame_s_timecode_event_fills_the_header_start(tmp_path):
    path = tmp_path / "t.take"
    header = {"timecode": {"rate": "25", "source": "free-run", "start": None}}
    with take.TakeWriter(path, header) as writer:
        writer.append_event({"event": "connected", "device": "p"})
        writer.append_event({"event": "timecode", "start": "10:00:00:00", "rate": "25"})
        writer.append_frame(wire.encode(wire.Frame()))
        writer.append_event({"event": "timecode", "start": "11:00:00:00", "rate": "25"})
    assert take.load(path).header["timecode"]["start"] == "10:00:00:00"
    # A take without the event keeps null; one from before timecode has no table at all.
    with take.TakeWriter(tmp_path / "u.take", header) as writer:
        writer.append_frame(wire.encode(wire.Frame()))
    assert take.load(tmp_path / "u.take").header["timecode"]["start"] is None
    with take.TakeWriter(tmp_path / "old.take", {"studio": {}}) as writer:
        writer.append_event({"event": "timecode", "start": "10:00:00:00"})
    assert "timecode" not in take.load(tmp_path / "old.take").header
