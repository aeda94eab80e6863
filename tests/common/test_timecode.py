"""SMPTE timecode of the studio clock (common/timecode.py), held to OpenTimelineIO's
``opentime`` (a well-kept implementation of SMPTE ST 12-1 drop-frame counting) frame by
frame over the first 11 minutes and round midnight at every rate, and on random frames
over the whole day; plus SMPTE's own anchor values, exact nanosecond instants, and every
error message.

This is a pure test (no ``blender`` mark): the Blender 4.5 venv, which lacks
opentimelineio, runs only ``pytest -m blender`` (Makefile ``pytest-blender45``) and
tests/conftest.py never collects a pure file there.
"""

from __future__ import annotations

import ast
import calendar
import math
import sys
from fractions import Fraction
from pathlib import Path

import opentimelineio.opentime as opentime
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lucy_live.common import timecode
from lucy_live.common.timecode import (
    NS_PER_DAY,
    NS_PER_SECOND,
    FrameGrid,
    Rate,
    Timecode,
    TimecodeError,
)

DF29, NDF29 = Rate.FPS_29_97_DF, Rate.FPS_29_97_NDF
DF59, NDF59 = Rate.FPS_59_94_DF, Rate.FPS_59_94_NDF
ALL_RATES = list(Rate)
ids = str


def otio_label(frame: int, rate: Rate) -> str:
    fps = float(rate.fps)
    return opentime.to_timecode(opentime.RationalTime(frame, fps), fps, rate.drop_frame)


def otio_frame(label: str, rate: Rate) -> int:
    value = opentime.from_timecode(label, float(rate.fps)).value
    assert value == int(value)
    return int(value)


# -- rates ---------------------------------------------------------------------------


def test_the_ten_rates_are_exact_fractions():
    assert {str(r): (r.fps, r.drop_frame) for r in Rate} == {
        "23.976": (Fraction(24000, 1001), False),
        "24": (Fraction(24), False),
        "25": (Fraction(25), False),
        "29.97df": (Fraction(30000, 1001), True),
        "29.97ndf": (Fraction(30000, 1001), False),
        "30": (Fraction(30), False),
        "50": (Fraction(50), False),
        "59.94df": (Fraction(60000, 1001), True),
        "59.94ndf": (Fraction(60000, 1001), False),
        "60": (Fraction(60), False),
    }
    assert all(isinstance(r.fps, Fraction) for r in Rate)


@pytest.mark.parametrize(
    "rate, nominal, dropped, per_day",
    [
        (Rate.FPS_23_976, 24, 0, 24 * 86400),
        (Rate.FPS_24, 24, 0, 24 * 86400),
        (Rate.FPS_25, 25, 0, 25 * 86400),
        (DF29, 30, 2, 30 * 86400 - 2 * 1296),  # 1296 = 1440 minutes less the 144 tenths
        (NDF29, 30, 0, 30 * 86400),
        (Rate.FPS_30, 30, 0, 30 * 86400),
        (Rate.FPS_50, 50, 0, 50 * 86400),
        (DF59, 60, 4, 60 * 86400 - 4 * 1296),
        (NDF59, 60, 0, 60 * 86400),
        (Rate.FPS_60, 60, 0, 60 * 86400),
    ],
    ids=ids,
)
def test_nominal_rate_drops_and_frames_per_day(rate, nominal, dropped, per_day):
    assert (rate.nominal, rate.dropped_per_minute, rate.frames_per_day) == (
        nominal,
        dropped,
        per_day,
    )


@pytest.mark.parametrize(
    "text, rate",
    [
        ("23.976", Rate.FPS_23_976),
        ("24", Rate.FPS_24),
        ("25", Rate.FPS_25),
        ("29.97df", DF29),
        ("29.97ndf", NDF29),
        ("29.97", NDF29),  # the bare family is non-drop on its own
        ("30", Rate.FPS_30),
        ("50", Rate.FPS_50),
        ("59.94df", DF59),
        ("59.94ndf", NDF59),
        ("59.94", NDF59),
        ("60", Rate.FPS_60),
        (" 29.97DF ", DF29),  # case and surrounding space do not matter
        ("59.94NDF", NDF59),
    ],
)
def test_rate_spellings(text, rate):
    assert Rate.parse(text) is rate
    assert Rate.parse(rate) is rate


def test_every_rate_parses_back_from_its_own_spelling():
    assert [Rate.parse(str(r)) for r in Rate] == ALL_RATES


@pytest.mark.parametrize(
    "text", ["23.98", "29.97 df", "29,97", "30df", "59.94d", "48", "", "24000/1001", 24]
)
def test_a_rate_not_on_the_list_is_named_with_the_allowed_forms(text):
    with pytest.raises(TimecodeError) as error:
        Rate.parse(text)
    message = str(error.value)
    assert repr(text) in message
    for form in ("23.976", "24", "25", "29.97df", "29.97ndf", "30", "50", "59.94df", "60"):
        assert form in message
    assert isinstance(error.value, ValueError)


# -- SMPTE anchors (by hand, not from a library) ----------------------------------------


@pytest.mark.parametrize(
    "rate, frame, label",
    [
        (DF29, 0, "00:00:00;00"),
        (DF29, 1799, "00:00:59;29"),
        (DF29, 1800, "00:01:00;02"),  # ;00 and ;01 of minute 1 are dropped
        (DF29, 3597, "00:01:59;29"),
        (DF29, 3598, "00:02:00;02"),
        (DF29, 17981, "00:09:59;29"),
        (DF29, 17982, "00:10:00;00"),  # minute 10 drops nothing
        (DF29, 17983, "00:10:00;01"),
        (DF29, 19782, "00:11:00;02"),
        (DF29, 107892, "01:00:00;00"),  # 108000 labels an hour less 108 dropped
        (DF29, 2589407, "23:59:59;29"),
        (DF59, 3599, "00:00:59;59"),
        (DF59, 3600, "00:01:00;04"),  # ;00 to ;03 dropped at 59.94 DF
        (DF59, 7196, "00:02:00;04"),
        (DF59, 35963, "00:09:59;59"),
        (DF59, 35964, "00:10:00;00"),
        (DF59, 215784, "01:00:00;00"),
        (DF59, 5178815, "23:59:59;59"),
        (NDF29, 1800, "00:01:00:00"),
        (NDF29, 108000, "01:00:00:00"),
        (Rate.FPS_23_976, 1440, "00:01:00:00"),  # labels count at 24
        (Rate.FPS_23_976, 86400, "01:00:00:00"),
        (Rate.FPS_25, 2159999, "23:59:59:24"),
        (Rate.FPS_60, 3600, "00:01:00:00"),
    ],
)
def test_smpte_anchor_labels(rate, frame, label):
    assert str(Timecode(frame, rate)) == label
    assert Timecode.parse(label, rate).frame == frame


# -- held to OpenTimelineIO, frame by frame ------------------------------------------


# Where OTIO 0.18.1 departs from SMPTE: at 29.97 and 59.94 *non-drop* its to_timecode
# rolls the day over after round(fps * 3600) * 24 frames (2589408, 5178816: the length of a
# drop-frame day) instead of after the 24 x 3600 x 30 (or 60) labels that a non-drop day
# holds (its C++ rounds only a ~24 rate to its nominal before computing the rollover). So
# frame 2589408 at 29.97 NDF is 00:00:00:00 to OTIO, and the labels 23:58:33:18 ..
# 23:59:59:29 never appear, while its own from_timecode("23:59:59:29", 29.97) is 2591999.
# A non-drop label counts at the nominal rate through 23:59:59:29 (ST 12-1; the
# ``timecode`` package agrees), so we hold to that: past OTIO's early rollover the label is
# checked through OTIO's from_timecode only.
OTIO_NON_DROP_ROLLOVER = {NDF29: 2589408, NDF59: 5178816}


def _compare_with_otio(rate: Rate, frames) -> None:
    day = rate.frames_per_day
    otio_rollover = OTIO_NON_DROP_ROLLOVER.get(rate, day)
    for frame in frames:
        tc = Timecode(frame, rate)
        label = str(tc)
        if otio_rollover == day:  # and OTIO wraps a count past the day as we do
            assert label == otio_label(frame, rate), f"frame {frame} at {rate}"
        elif frame % day < otio_rollover:
            assert label == otio_label(frame % day, rate), f"frame {frame} at {rate}"
        assert Timecode.parse(label, rate).frame == frame % day, label
        assert otio_frame(label, rate) == frame % day, label


@pytest.mark.parametrize("rate", list(OTIO_NON_DROP_ROLLOVER), ids=ids)
def test_otio_rolls_1000_1001_non_drop_over_early_and_we_do_not(rate):
    # Pins the departure described above (OTIO is pinned in pyproject.toml); if a newer
    # OTIO fixes it, this fails and OTIO_NON_DROP_ROLLOVER can go.
    early = OTIO_NON_DROP_ROLLOVER[rate]
    assert otio_label(early, rate) == "00:00:00:00"
    assert str(Timecode(early, rate)) == f"23:58:33:{early % rate.nominal:02d}"
    assert str(Timecode(rate.frames_per_day - 1, rate)) == f"23:59:59:{rate.nominal - 1}"
    assert otio_frame(f"23:59:59:{rate.nominal - 1}", rate) == rate.frames_per_day - 1


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_every_frame_of_the_first_eleven_minutes_agrees_with_otio(rate):
    # Past every minute boundary and the first ten-minute one (where drop-frame skips
    # nothing), into minute 10.
    _compare_with_otio(rate, range(rate.nominal * 60 * 11 + 1))


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_every_frame_round_midnight_agrees_with_otio(rate):
    # The last eleven minutes of the day (23:50 drops nothing, 23:51..23:59 do), then a
    # minute past midnight, which wraps to 00:00:00:00 upwards (OTIO wraps the same way).
    day = rate.frames_per_day
    _compare_with_otio(rate, range(day - rate.nominal * 60 * 11, day + rate.nominal * 60))


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_every_hour_boundary_agrees_with_otio(rate):
    per_hour = rate.frames_per_day // 24
    frames = (h * per_hour + d for h in range(25) for d in (-1, 0, 1))
    _compare_with_otio(rate, (f for f in frames if f >= 0))  # OTIO takes no negative count


@given(rate=st.sampled_from(ALL_RATES), data=st.data())
def test_random_frames_over_the_day_agree_with_otio(rate, data):
    frame = data.draw(st.integers(0, rate.frames_per_day - 1))
    _compare_with_otio(rate, [frame])


@given(rate=st.sampled_from(ALL_RATES), frame=st.integers(-(10**12), 10**12))
def test_any_count_wraps_into_the_day(rate, frame):
    tc = Timecode(frame, rate)
    assert 0 <= tc.frame < rate.frames_per_day
    assert tc.frame == frame % rate.frames_per_day
    assert tc == Timecode.parse(str(tc), rate)
    assert Timecode(frame + rate.frames_per_day, rate) == tc


@given(rate=st.sampled_from(ALL_RATES), data=st.data())
def test_every_valid_label_round_trips(rate, data):
    hh = data.draw(st.integers(0, 23))
    mm = data.draw(st.integers(0, 59))
    ss = data.draw(st.integers(0, 59))
    low = rate.dropped_per_minute if ss == 0 and mm % 10 else 0
    ff = data.draw(st.integers(low, rate.nominal - 1))
    tc = Timecode.from_fields(hh, mm, ss, ff, rate)
    assert tc.fields == (hh, mm, ss, ff)
    assert Timecode.parse(str(tc), rate) == tc
    assert otio_frame(str(tc), rate) == tc.frame


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_every_minute_of_the_day_follows_the_last(rate):
    # All 1440 minute boundaries (the 1296 where drop-frame drops and the 144 where it does
    # not), by hand rather than by library: the first label of each minute is the frame
    # after the last label of the minute before, and midnight follows 23:59:59:last.
    last_ff = rate.nominal - 1
    previous = Timecode.from_fields(23, 59, 59, last_ff, rate)
    assert previous.frame == rate.frames_per_day - 1
    for minute in range(24 * 60):
        hh, mm = divmod(minute, 60)
        first_ff = rate.dropped_per_minute if mm % 10 else 0
        first = Timecode.from_fields(hh, mm, 0, first_ff, rate)
        assert first == previous + 1, str(first)
        assert str(first - 1) == str(previous)
        assert first.fields == (hh, mm, 0, first_ff)
        previous = Timecode.from_fields(hh, mm, 59, last_ff, rate)
        per_minute = rate.nominal * 60 - first_ff
        assert previous - first == per_minute - 1, str(previous)


# -- the separator and the rate --------------------------------------------------------


@pytest.mark.parametrize("family, drop, non_drop", [("29.97", DF29, NDF29), ("59.94", DF59, NDF59)])
def test_with_a_bare_family_the_separator_decides(family, drop, non_drop):
    assert Timecode.parse("00:01:00;04", family).rate is drop
    assert Timecode.parse("00:01:00:00", family).rate is non_drop
    assert Timecode.parse("00:01:00;04", family) == Timecode.parse("00:01:00;04", drop)


def test_a_named_rate_and_a_separator_must_agree():
    assert Timecode.parse("00:01:00;02", "29.97df") == Timecode(1800, DF29)
    assert Timecode.parse("00:01:00:00", "29.97ndf") == Timecode(1800, NDF29)
    for text, rate in [
        ("00:01:00;02", "29.97ndf"),
        ("00:01:00;02", NDF29),
        ("00:01:00:02", "29.97df"),
        ("00:01:00:04", DF59),
        ("00:00:00;00", "25"),
        ("00:00:00;00", "23.976"),
    ]:
        with pytest.raises(TimecodeError):
            Timecode.parse(text, rate)


# -- errors: each names the value and the allowed form ------------------------------------


@pytest.mark.parametrize(
    "text, rate, parts",
    [
        ("1:02:03:04", "24", ["'1:02:03:04'", "HH:MM:SS:FF", "HH:MM:SS;FF"]),
        ("00:00:00", "24", ["'00:00:00'", "HH:MM:SS:FF"]),
        ("00:00:00:00:00", "24", ["'00:00:00:00:00'", "HH:MM:SS:FF"]),
        ("00.00.00.00", "24", ["'00.00.00.00'", "HH:MM:SS:FF"]),
        ("00:00:00;00 ", "29.97df", ["'00:00:00;00 '", "HH:MM:SS;FF"]),
        ("\u0660\u0660:00:00:00", "24", ["\u0660\u0660:00:00:00", "HH:MM:SS:FF"]),  # not ASCII
        ("00:00:00:24", "24", ["00:00:00:24", "FF 00..23", "HH:MM:SS:FF"]),
        ("00:00:00:24", "23.976", ["00:00:00:24", "FF 00..23", "23.976"]),
        ("00:00:00:25", "25", ["00:00:00:25", "FF 00..24", "HH:MM:SS:FF"]),
        ("00:00:00;30", "29.97df", ["00:00:00;30", "FF 00..29", "HH:MM:SS;FF"]),
        ("00:00:00:60", "60", ["00:00:00:60", "FF 00..59", "HH:MM:SS:FF"]),
        ("00:00:60:00", "30", ["00:00:60:00", "SS 00..59", "HH:MM:SS:FF"]),
        ("00:60:00;00", "59.94df", ["00:60:00;00", "MM 00..59", "HH:MM:SS;FF"]),
        ("24:00:00:00", "50", ["24:00:00:00", "HH 00..23", "HH:MM:SS:FF"]),
        ("99:00:00;00", "29.97", ["99:00:00;00", "HH 00..23", "HH:MM:SS;FF"]),
        ("00:01:00;00", "29.97df", ["00:01:00;00", "does not exist", ";00..;01", "00:01:00;02"]),
        ("00:01:00;01", "29.97df", ["00:01:00;01", "does not exist", "00:01:00;02"]),
        ("23:59:00;01", "29.97", ["23:59:00;01", "does not exist", "23:59:00;02"]),
        ("00:01:00;03", "59.94df", ["00:01:00;03", "does not exist", ";00..;03", "00:01:00;04"]),
        ("00:01:00;02", "29.97ndf", ["'00:01:00;02'", "HH:MM:SS:FF", "29.97df"]),
        ("00:01:00:02", "29.97df", ["'00:01:00:02'", "HH:MM:SS;FF", "29.97ndf"]),
        ("00:01:00:04", "59.94df", ["'00:01:00:04'", "HH:MM:SS;FF", "59.94ndf"]),
        ("00:00:00;00", "25", ["'00:00:00;00'", "HH:MM:SS:FF", "25 has no drop-frame"]),
        ("00:00:00;00", "30", ["'00:00:00;00'", "HH:MM:SS:FF", "30 has no drop-frame"]),
    ],
)
def test_every_timecode_error_names_the_value_and_the_allowed_form(text, rate, parts):
    with pytest.raises(TimecodeError) as error:
        Timecode.parse(text, rate)
    for part in parts:
        assert part in str(error.value)


@pytest.mark.parametrize("rate", [DF29, DF59], ids=ids)
def test_exactly_the_dropped_labels_are_refused(rate):
    drop = rate.dropped_per_minute
    for mm in range(60):
        for ff in range(rate.nominal):
            label = f"05:{mm:02d}:00;{ff:02d}"
            if mm % 10 and ff < drop:
                with pytest.raises(TimecodeError, match="does not exist"):
                    Timecode.parse(label, rate)
            else:
                assert str(Timecode.parse(label, rate)) == label


def test_the_wrong_types_are_refused():
    with pytest.raises(TypeError, match="frame must be an int"):
        Timecode(1.0, Rate.FPS_25)
    with pytest.raises(TypeError, match="frame must be an int"):
        Timecode(True, Rate.FPS_25)
    with pytest.raises(TypeError, match="rate must be a Rate"):
        Timecode(0, "25")
    with pytest.raises(TypeError, match="instant"):
        Timecode.from_ns(1.5e9, Rate.FPS_25)
    with pytest.raises(TypeError, match="instant"):
        Timecode.from_unix_ns(1.5e9, Rate.FPS_25)
    with pytest.raises(TypeError, match="frames FF"):
        Timecode.from_fields(0, 0, 0, 1.0, Rate.FPS_25)
    with pytest.raises(TimecodeError, match="not a timecode"):
        Timecode.parse(None, Rate.FPS_25)


# -- instants: exact integer nanoseconds ----------------------------------------------


# The frame containing 23:59:59.000 and the last nanosecond of the day, with its label,
# worked out by hand: floor(t * fps). At 23.976 and the NDF 1000/1001 rates the label is
# 86.3 s behind the wall; at DF it is ahead, and the last frames wrap into the next day.
END_OF_DAY = [
    (Rate.FPS_23_976, 2071504, "23:58:32:16", 2071528, "23:58:33:16"),
    (Rate.FPS_24, 2073576, "23:59:59:00", 2073599, "23:59:59:23"),
    (Rate.FPS_25, 2159975, "23:59:59:00", 2159999, "23:59:59:24"),
    (DF29, 2589380, "23:59:59;02", 2589410, "00:00:00;02"),
    (NDF29, 2589380, "23:58:32:20", 2589410, "23:58:33:20"),
    (Rate.FPS_30, 2591970, "23:59:59:00", 2591999, "23:59:59:29"),
    (Rate.FPS_50, 4319950, "23:59:59:00", 4319999, "23:59:59:49"),
    (DF59, 5178761, "23:59:59;05", 5178821, "00:00:00;05"),
    (NDF59, 5178761, "23:58:32:41", 5178821, "23:58:33:41"),
    (Rate.FPS_60, 5183940, "23:59:59:00", 5183999, "23:59:59:59"),
]


@pytest.mark.parametrize("rate, frame, label, last_frame, last_label", END_OF_DAY, ids=ids)
def test_the_frame_at_23_59_59_is_exact(rate, frame, label, last_frame, last_label):
    t = 86399 * 10**9
    assert frame == math.floor(Fraction(t, 10**9) * rate.fps)
    assert rate.frame_at_ns(t) == frame
    assert str(Timecode.from_ns(t, rate)) == label
    assert rate.frame_at_ns(NS_PER_DAY - 1) == last_frame
    assert str(Timecode.from_ns(NS_PER_DAY - 1, rate)) == last_label
    assert Timecode.from_ns(NS_PER_DAY, rate).frame == rate.frame_at_ns(NS_PER_DAY) % (
        rate.frames_per_day
    )


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_frame_starts_are_exact_late_in_the_day(rate):
    # Float seconds (ns / 1e9 * 29.97...) lose the nanosecond by the end of the day; the
    # integer arithmetic must put every boundary on the right nanosecond.
    last = rate.frame_at_ns(NS_PER_DAY - 1)
    for frame in range(last - 3000, last + 1):
        start = rate.frame_start_ns(frame)
        assert rate.frame_at_ns(start) == frame
        assert rate.frame_at_ns(start - 1) == frame - 1
        assert Fraction(start - 1) < Fraction(frame * 10**9) / rate.fps <= start


@given(rate=st.sampled_from(ALL_RATES), ns=st.integers(0, 30 * NS_PER_DAY))
def test_an_instant_lies_in_the_frame_it_is_given(rate, ns):
    frame = rate.frame_at_ns(ns)
    assert rate.frame_start_ns(frame) <= ns < rate.frame_start_ns(frame + 1)
    assert Fraction(frame) <= Fraction(ns, 10**9) * rate.fps < frame + 1
    tc = Timecode.from_ns(ns, rate)
    assert tc.frame == frame % rate.frames_per_day
    if frame < rate.frames_per_day:
        assert tc.start_ns() == rate.frame_start_ns(frame)


@pytest.mark.parametrize("rate", ALL_RATES, ids=ids)
def test_whole_seconds_start_frames_exactly_at_the_integer_rates(rate):
    if rate.fps.denominator != 1:
        # 1000/1001: 1001 s holds exactly 30000 (or 24000, 60000) frames.
        assert rate.frame_start_ns(int(rate.fps.numerator)) == 1001 * 10**9
        return
    assert Timecode.parse("01:00:00:00", rate).start_ns() == 3600 * 10**9
    assert str(Timecode.from_ns(3600 * 10**9, rate)) == "01:00:00:00"
    assert str(Timecode.from_ns(3600 * 10**9 - 1, rate)).startswith("00:59:59:")


def test_drop_frame_labels_keep_to_the_clock_and_non_drop_drifts():
    hour = 3600 * 10**9
    assert str(Timecode.from_ns(hour, DF29)) == "01:00:00;00"  # 3.6 ms early: frame 107892
    assert str(Timecode.from_ns(hour, NDF29)) == "00:59:56:12"  # 3.6 s behind
    assert str(Timecode.from_ns(10 * 60 * 10**9, DF59)) == "00:10:00;00"


def test_unix_time_gives_the_utc_time_of_day():
    midnight = calendar.timegm((2026, 12, 23, 0, 0, 0)) * 10**9
    assert midnight % NS_PER_DAY == 0
    t = midnight + ((21 * 60 + 14) * 60 + 37) * 10**9 + 500_000_000
    assert str(Timecode.from_unix_ns(t, Rate.FPS_25)) == "21:14:37:12"
    assert Timecode.from_unix_ns(t, DF29) == Timecode.from_ns(t - midnight, DF29)
    assert str(Timecode.from_unix_ns(midnight - 1, Rate.FPS_50)) == "23:59:59:49"


# -- arithmetic and order -----------------------------------------------------------


def test_adding_frames_crosses_drops_and_midnight():
    tc = Timecode.parse("00:00:59;29", DF29)
    assert str(tc + 1) == "00:01:00;02"
    assert str(1 + tc) == "00:01:00;02"
    assert str(Timecode.parse("00:01:00;02", DF29) - 1) == "00:00:59;29"
    assert str(Timecode.parse("00:09:59;59", DF59) + 1) == "00:10:00;00"
    assert str(Timecode.parse("00:10:59;59", DF59) + 1) == "00:11:00;04"
    last = Timecode.parse("23:59:59;29", DF29)
    assert str(last + 1) == "00:00:00;00"
    assert str(Timecode(0, DF29) - 1) == "23:59:59;29"
    assert last + DF29.frames_per_day == last
    assert str(Timecode.parse("23:59:59:24", Rate.FPS_25) + 26) == "00:00:01:00"


def test_differences_are_frames_within_the_day():
    a = Timecode.parse("00:00:59;29", DF29)
    b = Timecode.parse("00:01:00;02", DF29)
    assert b - a == 1
    assert a - b == -1
    assert Timecode.parse("01:00:00;00", DF29) - Timecode(0, DF29) == 107892
    assert Timecode.parse("01:00:00:00", NDF29) - Timecode(0, NDF29) == 108000
    assert Timecode(0, DF29) - Timecode.parse("23:59:59;29", DF29) == -2589407


@given(
    rate=st.sampled_from(ALL_RATES),
    frame=st.integers(0, 10**8),
    step=st.integers(-(10**8), 10**8),
)
def test_adding_then_subtracting_is_modular(rate, frame, step):
    tc = Timecode(frame, rate)
    moved = tc + step
    assert moved - step == tc
    assert (moved - tc) % rate.frames_per_day == step % rate.frames_per_day


def test_ordering_and_equality():
    early, late = Timecode(10, DF29), Timecode(11, DF29)
    assert early < late <= late and late > early >= early
    assert sorted([late, early]) == [early, late]
    assert Timecode(10, DF29) == early and hash(Timecode(10, DF29)) == hash(early)
    assert Timecode(10, NDF29) != early  # same frame number, another rate
    for compare in (
        lambda: early < Timecode(11, NDF29),
        lambda: early >= Timecode(11, Rate.FPS_30),
        lambda: early - Timecode(11, NDF29),
    ):
        with pytest.raises(TimecodeError, match="different rates"):
            compare()
    with pytest.raises(TypeError):
        early < 11  # noqa: B015
    with pytest.raises(TypeError):
        early + 1.0


def test_timecode_is_frozen():
    tc = Timecode(1, Rate.FPS_24)
    with pytest.raises(AttributeError):
        tc.frame = 2


# -- the layer -------------------------------------------------------------------------


def test_timecode_imports_only_the_standard_library():
    # common/ runs on Blender's own Python too: standard library (and numpy) only; this
    # module needs no numpy.
    tree = ast.parse(Path(timecode.__file__).read_text(encoding="utf-8"))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "no imports from the project"
            roots.add(node.module.split(".")[0])
    assert roots <= set(sys.stdlib_module_names), roots - set(sys.stdlib_module_names)


@pytest.mark.parametrize("rate", list(Rate), ids=str)
def test_a_frame_grid_counts_frames_from_its_anchor_both_ways(rate):
    anchor = 1_798_000_000_123_456_789
    grid = FrameGrid(rate, anchor, 1000)
    assert grid.start_ns(1000) == anchor and grid.frame_at(anchor) == 1000
    assert grid.frame_at(anchor - 1) == 999
    for frame in (1001, 1000 + 30 * 60 * 10, 1000 + rate.frames_per_day + 7):
        start = grid.start_ns(frame)
        assert grid.frame_at(start) == frame and grid.frame_at(start - 1) == frame - 1
    # Fractional frames before a frame's start, on the exact rate, rounded to the ns.
    assert grid.instant_ns(1010, 0) == grid.start_ns(1010)
    delay = round(Fraction(5, 2) * NS_PER_SECOND / rate.fps)
    assert grid.instant_ns(1010, 2.5) == grid.start_ns(1010) - delay
    assert grid.instant_ns(1010, 2) == grid.start_ns(1008) + (
        grid.start_ns(1010) - grid.start_ns(1008) - round(2 * NS_PER_SECOND / rate.fps)
    )
    assert grid.timecode(1000 + rate.frames_per_day) == Timecode(1000, rate)
    assert FrameGrid.from_dict(grid.to_dict()) == grid


def test_a_frame_grid_that_is_not_one_is_refused_naming_the_field():
    with pytest.raises(TimecodeError, match=r"status.grid.anchor_ns: expected an integer"):
        FrameGrid.from_dict({"rate": "25", "anchor_ns": "soon", "anchor_frame": 0}, "status.grid")
    with pytest.raises(TimecodeError, match="26"):
        FrameGrid.from_dict({"rate": "26", "anchor_ns": 0, "anchor_frame": 0})
    with pytest.raises(TimecodeError, match="expected a table"):
        FrameGrid.from_dict([1, 2])
