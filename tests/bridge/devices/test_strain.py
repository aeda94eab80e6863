"""Strain gauges: 5DT Data Glove 5 frames and comma-separated ADC lines."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import adc, glove5dt


def test_glove_frame_layout():
    frame = glove5dt.encode_frame((0.0, 0.25, 0.5, 0.75, 1.0), pitch=10, roll=20)
    assert frame[0] == 0x80 and len(frame) == 9
    assert frame[1:6] == bytes((0, 64, 128, 191, 255))
    assert frame[8] == sum(frame[1:8]) & 0xFF
    (record,) = glove5dt.Glove5dtParser().feed(frame)
    assert record.values == pytest.approx((0.0, 64 / 255, 128 / 255, 191 / 255, 1.0))


def test_glove_ten_byte_frames_and_no_checksum():
    frame = glove5dt.encode_frame((0.1,) * 5, frame_length=10)
    parser = glove5dt.Glove5dtParser(checksum="none", frame_length=10)
    assert len(parser.feed(frame * 3)) == 3


def test_glove_bad_checksum_is_skipped_and_counted():
    good = glove5dt.encode_frame((0.2, 0.4, 0.6, 0.8, 1.0))
    bad = good[:8] + bytes(((good[8] + 1) & 0xFF,))
    parser = glove5dt.Glove5dtParser()
    records = parser.feed(bad + good)
    assert len(records) == 1 and parser.stats.errors == 1


def test_glove_info_block():
    block = glove5dt.info_block()
    assert len(block) == 32 and block.startswith(b"BR")


def test_glove_bad_settings():
    with pytest.raises(glove5dt.GloveError, match="expected 'sum' or 'none'"):
        glove5dt.Glove5dtParser(checksum="crc")


bends = st.tuples(*[st.integers(0, 255).map(lambda v: v / 255)] * 5)


@settings(max_examples=150, deadline=None)
@given(
    frames=st.lists(bends, min_size=3, max_size=8),
    garbage=st.binary(max_size=40),
    garbage_at=st.integers(0, 7),
    cuts=st.lists(st.integers(0, 120), max_size=5),
)
def test_glove_garbage_costs_at_most_one_frame(frames, garbage, garbage_at, cuts, check_resync):
    # Fingers bend at most 0.5 between two frames: a plausible stream, so what the parser
    # drops is the garbage's doing (a larger jump is refused as implausible).
    for i in range(1, len(frames)):
        frames[i] = tuple(
            round((p + max(-0.5, min(0.5, v - p))) * 255) / 255
            for p, v in zip(frames[i - 1], frames[i], strict=True)
        )
    raw = [glove5dt.encode_frame(f) for f in frames]

    def same(got, want):
        return got.values == pytest.approx(want, abs=1e-9)

    # A checksum of one byte lets 1 in 256 false frames through: only the tail is promised.
    check_resync(
        glove5dt.Glove5dtParser, raw, frames, garbage, min(garbage_at, len(raw) - 1), cuts, same
    )


def test_adc_lines_scale_and_a_value_beyond_full_scale_is_refused_not_clamped():
    # A 10-bit converter cannot print 2000: the line is damaged, and clamping it to 1.0
    # would hand a damaged reading on as a good one.
    parser = adc.AdcParser(channels=3, full_scale=1023)
    records = parser.feed(b"0,511.5,2000\r\n0,511.5,1023\n1023,0,0\n")
    assert [r.values for r in records] == [pytest.approx((0.0, 0.5, 1.0))]
    assert parser.stats.rejected == 2
    assert parser.stats.details == {
        "strain outside 0..1": 1,
        "jump between consecutive records": 1,
    }


def test_adc_encode_line_round_trips():
    values = tuple(i / 8 for i in range(9))
    (record,) = adc.AdcParser().feed(adc.encode_line(values))
    assert record.values == pytest.approx(values, abs=0.5 / 1023)


@pytest.mark.parametrize(
    "line", [b"1,2\n", b"1,2,x\n", b"nan,1,2\n", b"1,,2\n", b"inf,1,2\n", b"1_0,1,2\n"]
)
def test_adc_bad_lines_are_dropped_and_counted(line):
    parser = adc.AdcParser(channels=3)
    assert parser.feed(line + b"1,2,3\n")[0].values == pytest.approx((1 / 1023, 2 / 1023, 3 / 1023))
    assert parser.stats.errors == 1


def test_adc_overlong_line_is_dropped_without_growing_the_buffer():
    parser = adc.AdcParser(channels=2)
    for _ in range(20):
        parser.feed(b"1" * 100)
        assert parser.pending_bytes <= adc.MAX_LINE
    assert parser.feed(b"\n5,6\n")[0].values == pytest.approx((5 / 1023, 6 / 1023))
    assert parser.stats.errors == 1


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=600))
def test_adc_arbitrary_bytes_never_raise(data):
    parser = adc.AdcParser()
    for start in range(0, len(data), 50):
        for record in parser.feed(data[start : start + 50]):
            assert len(record.values) == 9 and all(0.0 <= v <= 1.0 for v in record.values)
    assert parser.pending_bytes <= adc.MAX_LINE
