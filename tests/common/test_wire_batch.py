"""decode_batch: many datagrams at once must decode exactly as decode() does one by one."""

from __future__ import annotations

import struct
import zlib

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.common import wire
from lucy_live.common.body import POINT_COUNT


def _frame(rng: np.random.Generator, i: int, uniform: bool = False) -> wire.Frame:
    """A random frame; ``uniform`` ones all carry every point, 9 strain channels and the
    camera, so their datagrams are all of one length (as a take's are)."""
    frame = wire.Frame(sequence=i, capture_time_ns=1_000_000 * i + 7, sent_time_ns=3 * i)
    carried = np.ones(POINT_COUNT, bool) if uniform else rng.random(POINT_COUNT) < 0.8
    frame.status[carried] = rng.integers(0, 4, carried.sum())
    frame.positions = rng.normal(size=(7, 3))
    frame.orientations = rng.normal(size=(7, 4))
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
    return frame


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    corrupt=st.lists(st.integers(0, 39), max_size=5),
    uniform=st.booleans(),
)
def test_batch_matches_one_by_one(seed, corrupt, uniform):
    rng = np.random.default_rng(seed)
    datagrams = [bytearray(wire.encode(_frame(rng, i, uniform))) for i in range(40)]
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
