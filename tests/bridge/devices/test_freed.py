"""FreeD D1 byte for byte (PROTOCOLS.md example), checksum, stream resync, datagrams."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import freed
from lucy_live.bridge.samples import CameraRecord

EXAMPLE = bytes.fromhex("d1012d0000fac00000000000fa00ff8300017700000800000400000087")


def test_example_decodes_to_the_documented_values():
    assert len(EXAMPLE) == 29
    record = freed.decode_d1(EXAMPLE)
    assert record.camera_id == 1
    assert (record.pan, record.tilt, record.roll) == (90.0, -10.5, 0.0)
    assert record.position == pytest.approx((1.0, -0.5, 1.5))
    assert (record.zoom, record.focus, record.user) == (2048, 1024, 0)


def test_encoder_writes_the_example_byte_for_byte():
    record = CameraRecord(1, 90.0, -10.5, 0.0, (1.0, -0.5, 1.5), 2048, 1024, 0)
    assert freed.encode_d1(record) == EXAMPLE


def test_bad_checksum_and_type_name_the_byte():
    with pytest.raises(freed.FreedError, match=r"byte 28 \(checksum\) is 0x88; expected 0x87"):
        freed.decode_d1(EXAMPLE[:28] + b"\x88")
    with pytest.raises(freed.FreedError, match="byte 0 is 0xD2; expected 0xD1"):
        freed.decode_d1(b"\xd2" + EXAMPLE[1:])
    with pytest.raises(freed.FreedError, match="expected 29"):
        freed.decode_d1(EXAMPLE[:20])


def test_poll_message():
    poll = freed.encode_d0(0x01)
    assert poll[:3] == b"\xd0\x01\xd1" and (sum(poll[:3]) + poll[3]) & 0xFF == 0x40


def test_datagram_with_trailing_junk_keeps_the_message_and_counts_the_junk():
    parser = freed.FreedParser()
    records = parser.feed_datagram(EXAMPLE + b"\x00\x01\x02")
    assert len(records) == 1 and parser.stats.errors == 1
    assert parser.feed_datagram(EXAMPLE[:15]) == [] and parser.stats.errors == 2


def test_camera_id_filter():
    parser = freed.FreedParser(camera_id=2)
    assert parser.feed(EXAMPLE) == []


cameras = st.builds(
    CameraRecord,
    st.integers(0, 255),
    st.floats(-180, 180),
    st.floats(-90, 90),
    st.floats(-180, 180),
    st.tuples(*[st.floats(-50, 50)] * 3),  # within the working range (100 m)
    st.integers(0, (1 << 24) - 1),
    st.integers(0, (1 << 24) - 1),
    st.integers(0, 0xFFFF),
)


@settings(max_examples=150, deadline=None)
@given(
    # One message per camera: consecutive messages of one camera must not jump.
    records=st.lists(cameras, min_size=3, max_size=6, unique_by=lambda r: r.camera_id),
    garbage=st.binary(max_size=60),
    garbage_at=st.integers(0, 5),
    cuts=st.lists(st.integers(0, 200), max_size=5),
)
def test_stream_garbage_costs_at_most_one_message(records, garbage, garbage_at, cuts, check_resync):
    raw = [freed.encode_d1(r) for r in records]

    def same(got, want):
        return (
            got.zoom == want.zoom
            and got.focus == want.focus
            and got.pan == pytest.approx(want.pan, abs=1 / 32768)
            and got.position == pytest.approx(want.position, abs=1 / 64000)
        )

    check_resync(
        freed.FreedParser, raw, records, garbage, min(garbage_at, len(raw) - 1), cuts, same
    )


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=300))
def test_arbitrary_datagrams_never_raise(data):
    parser = freed.FreedParser()
    parser.feed_datagram(data)
    parser.feed(data)
    assert parser.pending_bytes < freed.D1_LENGTH
