"""decode_batch: many datagrams at once must decode exactly as decode() does one by one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.body import POINT_COUNT
from lucy_live.bridge import wire


def _frame(rng: np.random.Generator, i: int) -> wire.Frame:
    frame = wire.Frame(sequence=i, capture_time_ns=1_000_000 * i + 7, sent_time_ns=3 * i)
    carried = rng.random(POINT_COUNT) < 0.8
    frame.status[carried] = rng.integers(0, 4, carried.sum())
    frame.positions = rng.normal(size=(7, 3))
    frame.orientations = rng.normal(size=(7, 4))
    frame.age_us[:] = rng.integers(0, 5000, 7)
    if rng.random() < 0.7:
        frame.strain = rng.random(int(rng.integers(1, 12))).astype(np.float32)
        frame.strain_status = wire.STATUS_OK
    if rng.random() < 0.5:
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
@given(seed=st.integers(0, 2**32 - 1), corrupt=st.lists(st.integers(0, 39), max_size=5))
def test_batch_matches_one_by_one(seed, corrupt):
    rng = np.random.default_rng(seed)
    datagrams = [bytearray(wire.encode(_frame(rng, i))) for i in range(40)]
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


def test_garbage_is_rejected_not_raised():
    good = wire.encode(_frame(np.random.default_rng(1), 5))
    batch = wire.decode_batch([b"", b"LUCY", b"\x00" * 60, good, good[:-1]])
    assert batch.rejected == [0, 1, 2, 4] and len(batch) == 1 and batch.sequence[0] == 5
