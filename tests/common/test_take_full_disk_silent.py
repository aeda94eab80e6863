"""A take written onto a disk that refuses a write part-way stays readable to its last
whole record, and the failure names the take.

How the writes fail, without root: the recorder runs in a child process whose file-size
limit (``RLIMIT_FSIZE``) is a few kilobytes. The kernel then does what a full disk does:
the write that crosses the limit is written in part (a short count) and the next one
fails (``EFBIG`` here, ``ENOSPC`` there). Python ignores ``SIGXFSZ``, so the writer sees
the ``OSError``."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from lucy_live.common import take

resource = pytest.importorskip("resource")  # POSIX

RECORDER = """
import json, sys
from lucy_live.common import take, wire
from lucy_live.common.body import POINT_COUNT
import numpy as np
path = sys.argv[1]
written = 0
try:
    writer = take.TakeWriter(path, {"wire_version": 2, "note": "x" * int(sys.argv[2])})
except take.TakeError as error:
    print(json.dumps({"header_error": str(error)}))
    raise SystemExit(0)
error = None
for k in range(10_000):
    frame = wire.Frame(sequence=k, capture_time_ns=10**9 + k * 16_666_667)
    frame.status[:] = wire.STATUS_OK
    frame.orientations[:] = (1.0, 0.0, 0.0, 0.0)
    try:
        writer.append_frame(wire.encode(frame))
    except OSError as failure:
        error = {"errno": failure.errno, "filename": failure.filename, "text": str(failure)}
        break
    written += 1
try:
    writer.close()
except OSError:
    pass
print(json.dumps({"written": written, "error": error}))
"""


def _record_with_a_size_limit(path, limit_bytes: int, header_padding: int = 0) -> dict:
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    result = subprocess.run(
        [sys.executable, "-c", RECORDER, str(path), str(header_padding)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_a_write_the_disk_refuses_is_cut_back_to_the_last_whole_frame(tmp_path):
    path = tmp_path / "full.take"
    limit = 20_000
    outcome = _record_with_a_size_limit(path, limit)
    assert 10 < outcome["written"] < 10_000
    error = outcome["error"]
    assert error is not None and error["filename"] == str(path) and str(path) in error["text"]
    loaded = take.load(path)
    # Every frame the writer said it wrote is there; the one it could not write is not,
    # and no torn record is left behind (the failed write was cut back).
    assert loaded.report.frames == outcome["written"]
    assert loaded.report.truncated_bytes == 0 and loaded.report.corrupt_records == 0
    assert [f.sequence for f in loaded.frames] == list(range(outcome["written"]))
    assert path.stat().st_size <= limit


def test_a_take_whose_header_cannot_be_written_is_not_left_behind(tmp_path):
    path = tmp_path / "no-room.take"
    outcome = _record_with_a_size_limit(path, 4_000, header_padding=10_000)
    assert "cannot write the take's header" in outcome["header_error"]
    assert str(path) in outcome["header_error"]
    assert not path.exists()


def test_a_profile_event_fills_a_cast_entry_that_had_none(tmp_path):
    """A live recording starts at the first datagram, before the bridge announces a
    virtual performer's profile: the profile comes after, as an event."""
    from lucy_live.common import wire

    path = tmp_path / "live.take"
    cast = [{"id": 0, "name": "a", "devices": [], "profile": None}]
    cast.append({"id": 1, "name": "b", "devices": [], "profile": {"height": 1.6}})
    with take.TakeWriter(path, {"cast": cast, "wire_version": 2}) as writer:
        writer.append_frame(wire.encode(wire.Frame(sequence=0, capture_time_ns=1)))
        for who, height in ((0, 1.8), (1, 1.9), (0, 2.0)):
            event = {"event": take.PROFILE_EVENT, "performer": who, "profile": {"height": height}}
            writer.append_event(event)
    header = take.load(path).header
    assert [entry["profile"] for entry in header["cast"]] == [{"height": 1.8}, {"height": 1.6}]
