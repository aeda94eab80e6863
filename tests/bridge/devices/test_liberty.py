"""Polhemus Liberty binary records: header layout, payload, preamble resync."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import liberty


def test_record_layout_is_the_documented_header_then_floats():
    data = liberty.encode_record(
        3,
        (2, 7, 8),
        position_in=(1.0, 2.0, 3.0),
        quaternion=(1.0, 0.0, 0.0, 0.0),
        timestamp_ms=1234,
    )
    assert data[:2] == b"LY" and data[2] == 3 and data[3:4] == b"C" and data[4:5] == b" "
    assert struct.unpack_from("<h", data, 6)[0] == 32 == len(data) - 8
    parser = liberty.LibertyParser((2, 7, 8))
    (record,) = parser.feed(data)
    assert record.station == 3
    assert record.position == pytest.approx((0.0254, 0.0508, 0.0762))
    assert parser.last_timestamp_ms == 1234


def test_patriot_preamble():
    data = liberty.encode_record(1, preamble=b"PA")
    assert liberty.LibertyParser(model="patriot").feed(data)[0].station == 1
    assert liberty.LibertyParser(model="liberty").feed(data) == []


def test_wrong_payload_length_is_skipped():
    parser = liberty.LibertyParser((2, 7))
    wrong = liberty.encode_record(1, (2,))
    good = liberty.encode_record(2, (2, 7))
    assert [r.station for r in parser.feed(wrong + good)] == [2]
    assert parser.stats.errors == 1


def test_init_commands():
    assert liberty.init_commands((2, 7)) == [b"P\r", b"F1\r", b"U0\r", b"O*,2,7\r", b"C\r"]
    with pytest.raises(liberty.LibertyError, match="item 5 is unknown"):
        liberty.init_commands((2, 5))


@settings(max_examples=150, deadline=None)
@given(
    stations=st.lists(st.integers(1, 16), min_size=3, max_size=8),
    garbage=st.binary(max_size=60),
    garbage_at=st.integers(0, 7),
    cuts=st.lists(st.integers(0, 300), max_size=5),
)
def test_garbage_anywhere_costs_at_most_one_record(
    stations, garbage, garbage_at, cuts, check_resync
):
    raw = [liberty.encode_record(s, position_in=(s, -s, 0.5)) for s in stations]
    check_resync(
        liberty.LibertyParser,
        raw,
        stations,
        garbage,
        min(garbage_at, len(raw) - 1),
        cuts,
        lambda got, want: got.station == want,
    )


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=400))
def test_arbitrary_bytes_never_raise(data):
    parser = liberty.LibertyParser()
    for start in range(0, len(data), 31):
        parser.feed(data[start : start + 31])
    assert parser.pending_bytes < 8 + parser.payload_length
