"""Fault injection below both programs (issue 21, add-on-side gates): finite but absurd
values that pass the CRC, take files damaged where the reader looks first, and sequence
numbers and times that jump beyond plausibility."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.bridge import samples
from lucy_live.common import plausibility, take, wire
from lucy_live.common.sequence import Arrival, SequenceCounter

INT64_MAX = 2**63 - 1
SPACING_NS = 33_333_333


def plausible_frame(sequence: int = 0) -> wire.Frame:
    frame = wire.Frame(sequence=sequence, capture_time_ns=5_000_000_000 + sequence * SPACING_NS)
    frame.sent_time_ns = frame.capture_time_ns + 1_000_000
    frame.status[:] = wire.STATUS_OK
    frame.positions[:, 2] = 1.0
    frame.strain = np.full(9, 0.5, np.float32)
    frame.strain_status = wire.STATUS_OK
    frame.camera = wire.CameraState(pan=10.0, tilt=-5.0, roll=1.0, position=(0.0, -4.0, 1.6))
    return frame


def _absurd(kind: str) -> wire.Frame:
    frame = plausible_frame(7)
    if kind == "position":
        frame.positions[2] = (1e30, 0.0, 1.0)
    elif kind == "orientation":
        frame.orientations[3] = (50.0, 0.0, 0.0, 0.0)
    elif kind == "strain":
        frame.strain[4] = 1e30
    elif kind == "negative strain":
        frame.strain[0] = -0.5
    elif kind == "camera angle":
        frame.camera.tilt = 400.0
    elif kind == "camera position":
        frame.camera.position = (0.0, 1e9, 0.0)
    return frame


ABSURD = {
    "position": r"bytes 120-131 \(point 2 \(head\) position\).*metres from the studio origin",
    "orientation": r"point 3 \(hand.L\) orientation.*not a unit quaternion",
    "strain": r"strain channel 4.*expected 0..1",
    "negative strain": r"strain channel 0.*expected 0..1",
    "camera angle": r"camera tilt.*400",
    "camera position": r"camera position.*metres from the studio origin",
}


@pytest.mark.parametrize("kind", list(ABSURD))
def test_finite_but_absurd_values_with_a_valid_crc_are_refused_by_decode(kind):
    datagram = wire.encode(_absurd(kind))  # the encoder writes what it is given
    with pytest.raises(wire.WireError, match=ABSURD[kind]):
        wire.decode(datagram)


@pytest.mark.parametrize("kind", list(ABSURD))
def test_decode_batch_skips_and_counts_the_same_frames(kind):
    good = [wire.encode(plausible_frame(k)) for k in range(5)]
    datagrams = [*good[:2], wire.encode(_absurd(kind)), *good[2:]]
    batch = wire.decode_batch(datagrams)
    assert batch.rejected == [2]
    assert list(batch.sequence) == [0, 1, 2, 3, 4]
    assert np.abs(batch.positions).max() < plausibility.STUDIO_VOLUME_M


def test_plausible_frames_still_decode_at_the_edges_of_the_limits():
    frame = plausible_frame()
    edge = plausibility.STUDIO_VOLUME_M * 0.999
    frame.positions[0] = (edge, 0.0, 0.0)
    frame.orientations[1] = (1.004, 0.0, 0.0, 0.0)  # float32 rounding and a device's slack
    frame.strain[:] = (0.0, 1.0, 0.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5)
    frame.camera.pan, frame.camera.tilt, frame.camera.roll = -359.0, 90.0, 359.0
    back = wire.decode(wire.encode(frame))
    assert back.positions[0, 0] == pytest.approx(edge, rel=1e-6)
    assert len(wire.decode_batch([wire.encode(frame)]).rejected) == 0


def test_the_bridge_takes_its_tolerances_from_the_shared_rules():
    """One definition, not a copy: the bridge's defaults are common/plausibility's."""
    assert samples.TrackerLimits().unit_tolerance == plausibility.UNIT_TOLERANCE
    assert samples.CameraLimits().max_range_m == plausibility.CAMERA_RANGE_M
    assert samples.CameraLimits().max_angle_deg == plausibility.CAMERA_MAX_ANGLE_DEG
    assert plausibility.STUDIO_VOLUME_M == (
        plausibility.TRANSMITTER_PLACEMENT_LIMIT_M + plausibility.DEVICE_REACH_M
    )
    stats = samples.ParserStats()
    checker = samples.Plausibility(stats)
    assert checker.check(samples.StrainRecord((0.5, 1.5))) is None
    assert checker.check(samples.TrackerRecord(1, (0.0, 0.0, 1.0), (50.0, 0, 0, 0))) is None
    assert stats.rejected == 2


# --------------------------------------------------------------------------------------
# Take damage


def _write_take(path, count: int = 181) -> None:
    with take.TakeWriter(path, {"studio": {"output": {"rate_hz": 60}}}) as writer:
        for k in range(count):
            writer.append_frame(wire.encode(plausible_frame(k)))


def _first_record_span(data: bytes) -> tuple[int, int]:
    at = take.FILE_HEADER.size
    (length,) = take.struct.unpack_from("<I", data, at + 3)
    return at, at + take.RECORD_HEAD.size + length + take.CRC.size


def test_magic_and_first_header_record_destroyed_reads_the_copy_and_every_frame(tmp_path):
    path = tmp_path / "a.take"
    _write_take(path)
    damaged = bytearray(path.read_bytes())
    damaged[0:8] = b"\0" * 8
    start, end = _first_record_span(damaged)
    damaged[start:end] = bytes(end - start)  # the header record zeroed out
    (tmp_path / "b.take").write_bytes(bytes(damaged))
    loaded = take.load(tmp_path / "b.take")
    assert len(loaded.frames) == 181
    assert loaded.header["studio"]["output"]["rate_hz"] == 60
    assert "file header damaged" in loaded.report.header_damage
    assert "its copy was used" in loaded.report.header_damage


@pytest.mark.parametrize("byte", [10, 11])
@pytest.mark.parametrize("bit", range(8))
def test_a_flip_in_the_file_header_s_reserved_bytes_is_reported(tmp_path, byte, bit):
    path = tmp_path / "a.take"
    _write_take(path, 5)
    damaged = bytearray(path.read_bytes())
    damaged[byte] ^= 1 << bit
    (tmp_path / "b.take").write_bytes(bytes(damaged))
    loaded = take.load(tmp_path / "b.take")
    assert len(loaded.frames) == 5
    assert "bytes 10-11 (reserved)" in loaded.report.header_damage


def test_a_file_of_no_record_at_all_is_still_refused(tmp_path):
    path = tmp_path / "x.take"
    path.write_bytes(bytes(8) + bytes(500))
    with pytest.raises(take.TakeError, match="bytes 0-7"):
        take.load(path)


def test_a_crafted_take_s_absurd_frames_are_counted_not_read(tmp_path):
    path = tmp_path / "crafted.take"
    with take.TakeWriter(path, {}) as writer:
        for k in range(10):
            frame = _absurd("position") if k % 3 == 1 else plausible_frame(k)
            writer.append_frame(wire.encode(frame))
    loaded = take.load(path)
    assert len(loaded.frames) == 7 and loaded.report.bad_frames == 3
    batch = wire.decode_batch(take.load(path, decode_frames=False).datagrams)
    assert batch.rejected == [1, 4, 7]


# --------------------------------------------------------------------------------------
# Sequence numbers and times beyond plausibility


def _feed(counter: SequenceCounter, numbers, base_ns: int = 0) -> list[Arrival]:
    return [
        counter.classify(n, base_ns + n * SPACING_NS, base_ns + n * SPACING_NS + 1000)[0]
        for n in numbers
    ]


def test_one_datagram_far_ahead_in_sequence_and_time_does_not_capture_the_stream():
    counter = SequenceCounter()
    _feed(counter, range(100))
    kind, _, skipped = counter.classify(99 + 2**31 - 1, INT64_MAX, INT64_MAX)
    assert kind is Arrival.SUSPECT and skipped == 0
    kinds = _feed(counter, range(100, 200))
    assert kinds == [Arrival.NEWEST] * 100  # the real stream goes on
    assert counter.lost == 0 and counter.too_old == 0 and counter.suspect == 1
    assert counter.in_order == 200


def test_times_alone_jumping_ahead_do_not_capture_the_stream():
    counter = SequenceCounter()
    _feed(counter, range(50))
    assert counter.classify(50, INT64_MAX, INT64_MAX)[0] is Arrival.SUSPECT
    assert _feed(counter, range(51, 60)) == [Arrival.NEWEST] * 9
    assert counter.lost == 1  # 50 never came as a real frame


def test_a_forward_jump_of_two_to_the_31_does_not_count_two_billion_lost():
    counter = SequenceCounter()
    _feed(counter, range(10))
    for jump in (2**31 - 1, 2**31, 2**31 + 1, 10**6):
        counter.classify(9 + jump, 10 * SPACING_NS, 10 * SPACING_NS + 1000)
    assert counter.lost <= plausibility.MAX_SEQUENCE_JUMP


def test_a_real_jump_confirmed_by_the_next_frame_starts_a_new_stream():
    """A bridge that comes back after a long outage (numbers and times far on) is
    believed once a second frame agrees with the first."""
    counter = SequenceCounter()
    _feed(counter, range(10))
    later = 3600 * 10**9  # an hour later
    far = 10 + 10**7
    kinds = _feed(counter, range(far, far + 5), base_ns=later - far * SPACING_NS)
    assert kinds == [Arrival.SUSPECT, Arrival.RESTART] + [Arrival.NEWEST] * 3
    assert counter.lost == 0 and counter.restarts == 1


def test_a_flood_of_suspects_keeps_memory_bounded_and_the_stream_alive():
    counter = SequenceCounter()
    rng = np.random.default_rng(21)
    for k in range(2000):
        counter.classify(k, k * SPACING_NS, k * SPACING_NS + 1000)
        forged = int(rng.integers(0, 2**32))
        counter.classify(forged, int(rng.integers(0, 2**63)), int(rng.integers(0, 2**63)))
    assert counter.in_order >= 1990
    assert counter.gaps_waiting <= counter.window
