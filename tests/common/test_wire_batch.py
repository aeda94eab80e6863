"""decode_batch: many datagrams at once must decode exactly as decode() does one by one."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.common import wire
from lucy_live.common.body import POINT_COUNT
from lucy_live.common.timecode import Rate, Timecode

from ..wire_v1 import encode_v1

RATES = list(Rate)


def _frame(rng: np.random.Generator, i: int, uniform: bool = False) -> wire.Frame:
    """A random frame; ``uniform`` ones all carry every point, 9 strain channels and the
    camera, so their datagrams are all of one length (as a take's are)."""
    frame = wire.Frame(sequence=i, capture_time_ns=1_000_000 * i + 7, sent_time_ns=3 * i)
    carried = np.ones(POINT_COUNT, bool) if uniform else rng.random(POINT_COUNT) < 0.8
    frame.status[carried] = rng.integers(0, 4, carried.sum())
    frame.positions = rng.normal(size=(7, 3))
    orientations = rng.normal(size=(7, 4))  # unit quaternions: the decoder refuses others
    frame.orientations = orientations / np.linalg.norm(orientations, axis=1, keepdims=True)
    frame.age_us[:] = rng.integers(0, 5000, 7)
    if uniform or rng.random() < 0.7:
        width = 9 if uniform else int(rng.integers(1, 12))
        frame.strain = rng.random(width).astype(np.float32)
        frame.strain_status = wire.STATUS_OK
    if uniform or rng.random() < 0.5:
        frame.camera = wire.CameraState(
            camera_id=3,
            pan=float(rng.normal()),
            tilt=1.5,
            roll=-2.0,
            position=(1.0, 2.0, 3.0),
            zoom=int(rng.integers(0, 4096)),
            focus=77,
        )
    if uniform or rng.random() < 0.7:
        rate = RATES[int(rng.integers(0, len(RATES)))]
        frame.timecode = Timecode(int(rng.integers(0, rate.frames_per_day)), rate)
    if uniform or rng.random() < 0.7:
        frame.studio_time_ns = int(rng.integers(-(2**62), 2**62))
    frame.performer = int(rng.integers(0, 255))
    return frame


def _encoded(frame: wire.Frame, version: int) -> bytearray:
    return bytearray(wire.encode(frame) if version == 2 else encode_v1(frame))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    corrupt=st.lists(st.integers(0, 39), max_size=5),
    uniform=st.booleans(),
    versions=st.sampled_from(["v2", "v1", "mixed"]),
)
def test_batch_matches_one_by_one(seed, corrupt, uniform, versions):
    """Also over v1 datagrams (packed by hand) and takes that mix v1 and v2 rows."""
    rng = np.random.default_rng(seed)
    version_of = {"v2": [2] * 40, "v1": [1] * 40, "mixed": rng.integers(1, 3, 40).tolist()}
    datagrams = [
        _encoded(_frame(rng, i, uniform), version) for i, version in enumerate(version_of[versions])
    ]
    for index in corrupt:  # a flipped byte: the CRC no longer holds
        datagrams[index][int(rng.integers(0, len(datagrams[index])))] ^= 0x5A
    batch = wire.decode_batch(datagrams)
    expected, rejected = [], []
    for i, d in enumerate(datagrams):
        try:
            expected.append(wire.decode(d))
        except wire.WireError:
            rejected.append(i)
    assert batch.rejected == rejected
    assert len(batch) == len(expected)
    for k, frame in enumerate(expected):
        assert batch.sequence[k] == frame.sequence
        assert batch.capture_time_ns[k] == frame.capture_time_ns
        assert (batch.status[k] == frame.status).all()
        carried = frame.status != wire.STATUS_ABSENT
        assert np.allclose(batch.positions[k][carried], frame.positions[carried])
        assert np.allclose(batch.orientations[k][carried], frame.orientations[carried])
        n = len(frame.strain) if frame.strain_status != wire.STATUS_ABSENT else 0
        assert np.array_equal(batch.strain[k, :n], frame.strain[:n])
        assert (batch.strain[k, n:] == 0).all()
        if frame.camera is None:
            assert batch.camera_status is None or batch.camera_status[k] == wire.STATUS_ABSENT
        else:
            assert batch.camera_angles[k, 0] == frame.camera.pan
            assert tuple(batch.camera_lens[k]) == (frame.camera.zoom, frame.camera.focus)
        assert batch.timecode(k) == frame.timecode
        assert batch.studio_time(k) == frame.studio_time_ns
        assert batch.performer[k] == frame.performer
        if frame.timecode is None:
            assert (batch.timecode_rate[k], batch.timecode_frame[k]) == (wire.RATE_NONE, 0)
        if frame.studio_time_ns is None:
            assert batch.studio_time_ns[k] == wire.STUDIO_TIME_NONE
    assert batch.studio_time_ns.dtype == np.int64 and batch.performer.dtype == np.uint8


def test_datagrams_of_one_length_with_a_bad_header_or_value_are_each_left_out():
    """The path for datagrams all of one length (a take's): a wrong length field, a point
    id out of range and a NaN, each behind a good CRC, reject that datagram alone."""
    rng = np.random.default_rng(4)
    frames = [_frame(rng, i, uniform=True) for i in range(12)]
    datagrams = [bytearray(wire.encode(f)) for f in frames]
    y_of_point_2 = wire.HEADER.size + 2 * wire.POINT.size + 8  # after id, status, x
    datagrams[5][y_of_point_2 : y_of_point_2 + 4] = struct.pack("<f", float("nan"))
    datagrams[3][6] ^= 0x01  # the length field
    datagrams[8][wire.HEADER.size] = POINT_COUNT  # the first point's id

    def resealed(d: bytearray) -> bytes:  # a CRC that holds again
        body = bytes(d[: -wire.CRC.size])
        return body + wire.CRC.pack(zlib.crc32(body))

    batch = wire.decode_batch([resealed(d) for d in datagrams])
    assert batch.rejected == [3, 5, 8]
    assert batch.sequence.tolist() == [i for i in range(12) if i not in (3, 5, 8)]
    kept = [f for i, f in enumerate(frames) if i not in (3, 5, 8)]
    assert np.allclose(batch.positions, [f.positions for f in kept])
    assert np.array_equal(batch.strain, [f.strain for f in kept])


def test_garbage_is_rejected_not_raised():
    good = wire.encode(_frame(np.random.default_rng(1), 5))
    batch = wire.decode_batch([b"", b"LUCY", b"\x00" * 60, good, good[:-1]])
    assert batch.rejected == [0, 1, 2, 4] and len(batch) == 1 and batch.sequence[0] == 5
    for same_length in ([b"", b""], [b"\x00" * 60] * 3, [good[:-1]] * 2):
        batch = wire.decode_batch(same_length)
        assert len(batch) == 0 and batch.rejected == list(range(len(same_length)))


def _resealed(d: bytearray) -> bytes:
    body = bytes(d[: -wire.CRC.size])
    return body + wire.CRC.pack(zlib.crc32(body))


def test_v2_header_refusals_leave_out_just_those_rows_as_decode_refuses_them():
    """Behind a good CRC, on the path for datagrams of one length: an unknown rate code, a
    drop flag the rate disagrees with, a frame count past the day, performer 255, and a
    frame count without a rate; decode() refuses each, the batch leaves each out."""
    rng = np.random.default_rng(9)
    frames = [_frame(rng, i, uniform=True) for i in range(10)]
    frames[4].timecode = Timecode(0, Rate.FPS_59_94_DF)
    datagrams = [bytearray(wire.encode(f)) for f in frames]
    datagrams[1][43] = 11
    datagrams[2][5] ^= wire.FLAG_DROP_FRAME
    rate = wire.RATE_BY_CODE[datagrams[3][43]]
    struct.pack_into("<I", datagrams[3], 12, rate.frames_per_day)
    datagrams[4][43] = wire.RATE_CODES[Rate.FPS_59_94_NDF]  # the drop flag stays set
    datagrams[6][42] = 255
    datagrams[7][43] = wire.RATE_NONE
    datagrams[7][5] &= ~wire.FLAG_DROP_FRAME  # so that the frame count is what is wrong
    sealed = [_resealed(d) for d in datagrams]
    refused = []
    for i, d in enumerate(sealed):
        try:
            wire.decode(d)
        except wire.WireError:
            refused.append(i)
    assert refused == [1, 2, 3, 4, 6, 7]
    batch = wire.decode_batch(sealed)
    assert batch.rejected == refused
    assert batch.sequence.tolist() == [0, 5, 8, 9]
    kept = [frames[i] for i in (0, 5, 8, 9)]
    assert [batch.timecode(k) for k in range(4)] == [f.timecode for f in kept]
    assert batch.performer.tolist() == [f.performer for f in kept]


def test_a_v2_header_too_short_for_its_version_is_rejected_not_raised():
    good = wire.encode(_frame(np.random.default_rng(2), 1))
    short = bytearray(good[:40])  # a whole v1 header's worth, not a v2 one
    struct.pack_into("<H", short, 6, len(short))
    short = _resealed(short)
    with pytest.raises(wire.WireError, match="a v2 frame has at least 48"):
        wire.decode(short)
    batch = wire.decode_batch([short, good])
    assert batch.rejected == [0] and batch.sequence.tolist() == [1]
    batch = wire.decode_batch([short, short])  # one length: the table path
    assert batch.rejected == [0, 1] and len(batch) == 0


def test_version_three_is_rejected():
    data = bytearray(wire.encode(_frame(np.random.default_rng(3), 1)))
    data[4] = 3
    batch = wire.decode_batch([_resealed(data)] * 2)
    assert batch.rejected == [0, 1] and len(batch) == 0


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=120), st.sampled_from([None, 1, 2])), max_size=6))
def test_random_bytes_are_rejected_by_the_batch_as_decode_refuses_them(items):
    """Garbage behind a plausible start (magic, a version, a length that holds, a CRC that
    holds): decode() raises only WireError, and the batch raises nothing, rejecting the
    same datagrams."""
    datagrams = []
    for tail, version in items:
        if version is None:
            datagrams.append(tail)
            continue
        flags = tail[0] if tail else 0
        body = b"LUCY" + bytes((version, flags)) + struct.pack("<H", 8 + len(tail) + 4) + tail
        datagrams.append(body + wire.CRC.pack(zlib.crc32(body)))
    refused = []
    for i, d in enumerate(datagrams):
        try:
            wire.decode(d)
        except wire.WireError:
            refused.append(i)
    assert wire.decode_batch(datagrams).rejected == refused
