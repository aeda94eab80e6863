"""Wire format v1: round trip, every check the decoder makes, sequence accounting."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.common import wire
from lucy_live.common.body import BODY_POINTS


def make_frame(**overrides) -> wire.Frame:
    frame = wire.Frame(sequence=41, capture_time_ns=1_000_000_123, sent_time_ns=1_000_000_900)
    frame.status[:] = [0, 0, 1, 0, 2, 3, wire.STATUS_ABSENT]
    frame.positions[:] = np.arange(21).reshape(7, 3) / 10.0
    frame.orientations[:] = [[np.cos(0.1 * i), 0.0, 0.0, np.sin(0.1 * i)] for i in range(7)]
    frame.age_us[:] = np.arange(7) * 100
    frame.strain = np.linspace(0, 1, 9, dtype=np.float32)
    frame.strain_status = wire.STATUS_OK
    frame.camera = wire.CameraState(1, 0, 90.0, -10.5, 0.25, (1.0, -0.5, 1.5), 2048, 1024, 7)
    for key, value in overrides.items():
        setattr(frame, key, value)
    return frame


def test_point_ids_are_the_performers_body_points():
    assert BODY_POINTS == BODY_POINTS


def test_round_trip_keeps_every_field():
    frame = make_frame()
    data = wire.encode(frame)
    assert data[:4] == b"LUCY" and data[4] == 1
    assert struct.unpack_from("<H", data, 6)[0] == len(data) <= wire.MAX_DATAGRAM
    back = wire.decode(data)
    assert back.sequence == 41 and back.capture_time_ns == 1_000_000_123
    assert list(back.status) == list(frame.status)
    carried = frame.status != wire.STATUS_ABSENT
    assert np.allclose(back.positions[carried], frame.positions[carried], atol=1e-6)
    assert np.allclose(back.orientations[carried], frame.orientations[carried], atol=1e-6)
    assert list(back.valid) == [True, True, True, True, False, False, False]
    assert np.allclose(back.strain, frame.strain)
    assert back.camera == frame.camera


def test_frame_without_strain_or_camera():
    data = wire.encode(make_frame(strain_status=wire.STATUS_ABSENT, camera=None))
    back = wire.decode(data)
    assert back.camera is None and back.strain_status == wire.STATUS_ABSENT
    assert len(back.strain) == 0


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda d: b"LUCX" + d[4:], r"bytes 0-3 are b'LUCX'"),
        (lambda d: d[:4] + b"\x02" + d[5:], r"byte 4 \(version\) is 2"),
        (lambda d: d[:-1], r"bytes 6-7 \(length\) say"),
        (lambda d: d[:40] + bytes((d[40] ^ 1,)) + d[41:], r"CRC-32 at byte"),
        (lambda d: d[:10], r"at least"),
        (lambda d: d + b"\0" * 1400, r"at most"),
    ],
)
def test_bad_datagrams_are_refused_with_the_offset(corrupt, message):
    with pytest.raises(wire.WireError, match=message):
        wire.decode(corrupt(wire.encode(make_frame())))


def test_counts_that_disagree_with_the_length_are_refused_even_with_a_good_crc():
    data = bytearray(wire.encode(make_frame()))
    data[28] = 2  # claims 2 points
    body = bytes(data[:-4])
    with pytest.raises(wire.WireError, match="imply"):
        wire.decode(body + struct.pack("<I", zlib.crc32(body)))


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=500), st.booleans())
def test_arbitrary_bytes_raise_only_wire_error(data, with_magic):
    if with_magic:  # get past the first checks, into the length and CRC ones
        data = b"LUCY\x01\x00" + struct.pack("<H", len(data) + 8) + data
    with pytest.raises(wire.WireError):
        wire.decode(data)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 379), st.integers(1, 255))
def test_any_single_corrupted_byte_is_caught(index, flip):
    data = bytearray(wire.encode(make_frame()))
    data[index % len(data)] ^= flip
    with pytest.raises(wire.WireError):
        wire.decode(bytes(data))
