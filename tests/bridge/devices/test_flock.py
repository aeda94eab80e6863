"""Flock of Birds words, records and group mode, byte for byte, with phasing-bit resync."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import flock
from lucy_live.common.rotation_floats import (
    euler_deg_from_quat,
    quat_angle_deg,
    quat_from_euler_deg,
)

EXAMPLE_Y = bytes.fromhex("80205572 2a050020 00707b3f")
POSITION_ANGLES = flock.DATA_MODES["position_angles"]
POSITION_QUATERNION = flock.DATA_MODES["position_quaternion"]


def test_example_y_record_decodes_to_the_documented_values():
    parser = flock.FlockParser({1: POSITION_ANGLES}, scale_in=36, group=False)
    (record,) = parser.feed(EXAMPLE_Y)
    x, y, z = (v / 0.0254 for v in record.position)
    assert (x, y, z) == pytest.approx((18.0, -7.50, 3.00), abs=0.005)
    azimuth, elevation, roll = euler_deg_from_quat(record.orientation)
    assert (azimuth, elevation, roll) == pytest.approx((90.0, -45.0, 179.9), abs=0.02)


def test_example_y_record_is_what_the_encoder_writes():
    encoded = flock.encode_record(
        POSITION_ANGLES, position_in=(18.0, -7.5, 3.0), euler_deg=(90.0, -45.0, 179.9)
    )
    assert encoded == EXAMPLE_Y


def test_word_decoding_follows_the_documented_formula():
    for lo, hi in [(0x80, 0x20), (0x55, 0x72), (0x7B, 0x3F), (0x00, 0x00), (0xFF, 0x7F)]:
        word = (((lo & 0x7F) << 1 | hi << 8) << 1) & 0xFFFF
        signed = word - 65536 if word >= 32768 else word
        assert flock.decode_word(lo, hi) == signed


@pytest.mark.parametrize("scale_in", [36, 72])
def test_scales_and_saturation(scale_in):
    mode = flock.DATA_MODES["position"]
    data = flock.encode_record(mode, position_in=(30.0, -35.9, 200.0), scale_in=scale_in)
    (record,) = flock.FlockParser({1: mode}, scale_in=scale_in, group=False).feed(data)
    resolution_in = scale_in / 8192.0
    assert record.position[0] / 0.0254 == pytest.approx(30.0, abs=resolution_in)
    assert record.position[1] / 0.0254 == pytest.approx(-35.9, abs=resolution_in)
    # Beyond full scale the word saturates rather than wrapping.
    assert record.position[2] / 0.0254 == pytest.approx(scale_in, abs=resolution_in)


def test_group_mode_position_quaternion_with_address_bytes():
    q = quat_from_euler_deg(30.0, 10.0, -20.0)
    modes = {address: POSITION_QUATERNION for address in range(1, 8)}
    data = b"".join(
        flock.encode_record(
            POSITION_QUATERNION,
            position_in=(a, -a, 2 * a),
            quaternion=q,
            scale_in=72,
            address=a,
        )
        for a in range(1, 8)
    )
    assert len(data) == 7 * 15
    records = flock.FlockParser(modes, scale_in=72, group=True).feed(data)
    assert [r.station for r in records] == list(range(1, 8))
    assert records[6].position[2] / 0.0254 == pytest.approx(14.0, abs=72 / 8192)
    assert all(quat_angle_deg(r.orientation, q) < 0.05 for r in records)


def test_a_record_cut_short_restarts_at_the_next_phasing_bit():
    mode = POSITION_ANGLES
    good = flock.encode_record(mode, position_in=(1.0, 2.0, 3.0))
    parser = flock.FlockParser({1: mode}, group=False)
    records = parser.feed(good[:7] + good + good)
    assert len(records) == 2
    assert parser.stats.errors == 1 and parser.stats.bytes_skipped == 7


def test_group_record_with_unknown_address_is_dropped():
    parser = flock.FlockParser({1: POSITION_ANGLES, 2: POSITION_ANGLES}, group=True)
    bad = flock.encode_record(POSITION_ANGLES, address=9)
    good = flock.encode_record(POSITION_ANGLES, position_in=(5, 5, 5), address=2)
    records = parser.feed(bad + good)
    assert [r.station for r in records] == [2]
    assert parser.stats.errors == 1


def test_init_sequence_is_autoconfig_modes_group_stream():
    steps = flock.init_sequence(7, POSITION_QUATERNION, scale_in=72)
    assert steps[0] == (b"P\x32\x07", 0.35)
    assert (bytes((0xF1,)) + b"]", 0.0) in steps
    assert (bytes((0xF7,)) + b"P\x03\x01\x00", 0.0) in steps
    assert steps[-2][0] == b"P\x23\x01" and steps[-1][0] == b"@"


def test_bad_settings_name_the_expected_form():
    with pytest.raises(flock.FlockError, match="expected 36 or 72"):
        flock.FlockParser({1: POSITION_ANGLES}, scale_in=48)
    with pytest.raises(flock.FlockError, match=r"expected 1\.\.14"):
        flock.init_sequence(20, POSITION_ANGLES, scale_in=36)


inches = st.floats(-35.0, 35.0)
angles = st.tuples(st.floats(-179, 179), st.floats(-89, 89), st.floats(-179, 179))


@settings(max_examples=150, deadline=None)
@given(
    mode=st.sampled_from([POSITION_ANGLES, POSITION_QUATERNION]),
    poses=st.lists(st.tuples(inches, inches, inches, angles), min_size=3, max_size=9),
    garbage=st.binary(max_size=60),
    garbage_at=st.integers(0, 8),
    cuts=st.lists(st.integers(0, 200), max_size=6),
    group=st.booleans(),
)
def test_garbage_anywhere_costs_at_most_one_record(
    mode, poses, garbage, garbage_at, cuts, group, check_resync
):
    birds = 3 if group else 1
    # Each bird keeps one pose: a plausible stream, so what the parser drops is the
    # garbage's doing (a bird jumping metres between two records is refused).
    poses = [poses[(i % birds) % len(poses)] for i in range(len(poses))]
    raw, expected = [], []
    for i, (x, y, z, euler) in enumerate(poses):
        address = 1 + i % birds
        raw.append(
            flock.encode_record(
                mode,
                position_in=(x, y, z),
                euler_deg=euler,
                quaternion=quat_from_euler_deg(*euler),
                address=address if group else None,
            )
        )
        expected.append((address, (x, y, z)))

    def same(got, want):
        return got.station == want[0] and all(
            math.isclose(g / 0.0254, w, abs_tol=36 / 8192 + 1e-6)
            for g, w in zip(got.position, want[1], strict=True)
        )

    parser = check_resync(
        lambda: flock.FlockParser({a: mode for a in range(1, birds + 1)}, group=group),
        raw,
        expected,
        garbage,
        min(garbage_at, len(raw) - 1),
        cuts,
        same,
    )
    assert parser.pending_bytes <= parser.longest_record_bytes


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=500), group=st.booleans())
def test_arbitrary_bytes_never_raise_and_the_buffer_stays_bounded(data, group):
    modes = {1: POSITION_ANGLES, 2: POSITION_QUATERNION} if group else {1: POSITION_ANGLES}
    parser = flock.FlockParser(modes, group=group)
    for start in range(0, len(data), 29):
        parser.feed(data[start : start + 29])
    assert parser.pending_bytes <= parser.longest_record_bytes


def test_physically_impossible_records_are_rejected_and_counted():
    # Elevation is +-90 degrees by definition; a quaternion the bird sends is unit length.
    parser = flock.FlockParser({1: POSITION_ANGLES}, group=False)
    assert parser.feed(flock.encode_record(POSITION_ANGLES, euler_deg=(0.0, 120.0, 0.0))) == []
    assert parser.stats.errors == 1
    parser = flock.FlockParser({1: POSITION_QUATERNION}, group=False)
    half = (0.5, 0.0, 0.0, 0.0)
    assert parser.feed(flock.encode_record(POSITION_QUATERNION, quaternion=half)) == []
    assert len(parser.feed(flock.encode_record(POSITION_QUATERNION))) == 1
