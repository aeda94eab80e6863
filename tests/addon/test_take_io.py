"""Reading bridge take files into arrays for the bake (real take files, no Blender)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.take_io import load_take
from lucy_live.common import take, wire  # the add-on's own copy of the bridge modules
from lucy_live.common.timecode import Rate, Timecode

from ..wire_v1 import encode_v1


def _frame(i: int, camera: bool) -> wire.Frame:
    frame = wire.Frame(sequence=i, capture_time_ns=5_000_000_000 + i * 8_333_333)
    frame.positions[:, 0] = i * 0.01
    frame.status[:] = wire.STATUS_OK
    frame.status[2] = wire.STATUS_LOST if i == 3 else wire.STATUS_OK
    frame.strain = np.full(9, 0.5, dtype=np.float32)
    frame.strain_status = wire.STATUS_OK
    if camera:
        frame.camera = wire.CameraState(pan=float(i), position=(1.0, 2.0, 3.0), zoom=100, focus=200)
    return frame


def _write(path, count: int, camera: bool = True) -> None:
    with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
        for i in range(count):
            writer.append_frame(wire.encode(_frame(i, camera)))


def test_take_to_arrays(tmp_path):
    path = tmp_path / "clip.take"
    _write(path, 10)
    arrays = load_take(path)
    assert arrays.positions.shape == (10, 7, 3)
    assert np.allclose(arrays.times_s, np.arange(10) * 8_333_333 / 1e9)
    assert np.allclose(arrays.positions[:, 0, 0], np.arange(10) * 0.01, atol=1e-6)
    assert not arrays.valid[3, 2] and arrays.valid[4, 2]
    assert arrays.strain.shape == (10, 9)
    assert arrays.camera[:, 0].tolist() == list(range(10))
    assert arrays.camera_valid.all()
    assert arrays.header["studio"] == {"name": "test"}
    assert "10 frames" in arrays.describe()


def test_frames_recorded_out_of_capture_order_come_back_in_it(tmp_path):
    """A datagram that arrived late is recorded after later frames; the arrays are in
    capture order, every column moved with its frame."""
    path = tmp_path / "late.take"
    recorded = [0, 1, 4, 2, 3, 5, 6]
    with take.TakeWriter(path, {}) as writer:
        for i in recorded:
            writer.append_frame(wire.encode(_frame(i, camera=True)))
    arrays = load_take(path)
    assert np.allclose(arrays.times_s, np.arange(7) * 8_333_333 / 1e9)
    assert np.allclose(arrays.positions[:, 0, 0], np.arange(7) * 0.01, atol=1e-6)
    assert arrays.camera[:, 0].tolist() == list(range(7))
    assert not arrays.valid[3, 2] and arrays.valid[4, 2]  # frame 3's lost point moved too


def test_crash_cut_take_keeps_every_complete_frame(tmp_path):
    path = tmp_path / "cut.take"
    _write(path, 20, camera=False)
    data = path.read_bytes()
    path.write_bytes(data[:-7])  # the recorder died mid-record
    arrays = load_take(path)
    assert len(arrays.times_s) == 19 and arrays.camera is None
    assert "torn last record" in arrays.describe()


def test_a_take_without_frames_is_refused(tmp_path):
    path = tmp_path / "empty.take"
    _write(path, 1)
    with pytest.raises(take.TakeError, match="needs 2"):
        load_take(path)


def test_frames_carrying_non_finite_values_are_refused_as_bad_frames(tmp_path):
    # A take written before the encoder refused NaN (or damaged on disk with a CRC that
    # still matches) must not hand NaN to the bake.
    import struct
    import zlib

    path = tmp_path / "nan.take"
    with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
        for i in range(6):
            datagram = bytearray(wire.encode(_frame(i, camera=False)))
            if i % 2:
                struct.pack_into("<f", datagram, wire.HEADER.size + 4, float("nan"))
                datagram[-4:] = struct.pack("<I", zlib.crc32(bytes(datagram[:-4])))
            writer.append_frame(bytes(datagram))
    arrays = load_take(path)
    assert len(arrays.times_s) == 3 and arrays.report.bad_frames == 3
    assert np.isfinite(arrays.positions).all()


def _timed(i: int) -> wire.Frame:
    """Frame ``i`` at 120 Hz with its studio time, its 29.97 DF timecode and performer 2."""
    frame = _frame(i, camera=True)
    frame.studio_time_ns = 1_798_243_200_000_000_000 + i * 8_333_333
    frame.timecode = Timecode.parse("09:59:59;29", Rate.FPS_29_97_DF) + i // 4
    frame.performer = 2
    return frame


def test_v2_columns_come_with_the_take_in_capture_order(tmp_path):
    path = tmp_path / "timed.take"
    recorded = [0, 1, 5, 2, 3, 4, 6, 7]  # one late datagram
    with take.TakeWriter(path, {}) as writer:
        for i in recorded:
            writer.append_frame(wire.encode(_timed(i)))
    arrays = load_take(path)
    assert arrays.studio_time_ns.tolist() == [_timed(i).studio_time_ns for i in range(8)]
    assert [str(arrays.timecode(k)) for k in (0, 3, 4, 7)] == [
        "09:59:59;29",
        "09:59:59;29",
        "10:00:00;00",
        "10:00:00;00",
    ]
    assert set(arrays.timecode_rate.tolist()) == {wire.RATE_CODES[Rate.FPS_29_97_DF]}
    assert arrays.performer.tolist() == [2] * 8


def test_a_take_recorded_before_v2_loads_as_it_did(tmp_path):
    """v1 datagrams, packed by hand from the v1 table: the same arrays as the v2 take of
    the same frames, and the new columns say "none" and performer 0."""
    old, new = tmp_path / "v1.take", tmp_path / "v2.take"
    for path, encode in ((old, encode_v1), (new, wire.encode)):
        with take.TakeWriter(path, {"studio": {"name": "test"}}) as writer:
            for i in range(10):
                writer.append_frame(encode(_frame(i, camera=True)))
    v1, v2 = load_take(old), load_take(new)
    assert all(d[4] == 1 for d in take.load(old).datagrams)
    assert v1.report.bad_frames == 0 and "10 frames" in v1.describe()
    for name in ("times_s", "positions", "orientations", "valid", "strain", "camera"):
        assert np.array_equal(getattr(v1, name), getattr(v2, name)), name
    assert v1.start_ns == v2.start_ns
    assert (v1.studio_time_ns == wire.STUDIO_TIME_NONE).all()
    assert (v1.timecode_rate == 0).all() and (v1.timecode_frame == 0).all()
    assert (v1.performer == 0).all() and v1.timecode(0) is None
