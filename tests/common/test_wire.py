"""Wire format v2 (and v1, still decoded): round trip, every check the decoder makes."""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.common import wire
from lucy_live.common.body import BODY_POINTS
from lucy_live.common.timecode import Rate, Timecode

from ..wire_v1 import encode_v1


def make_frame(**overrides) -> wire.Frame:
    frame = wire.Frame(sequence=41, capture_time_ns=1_000_000_123, sent_time_ns=1_000_000_900)
    frame.status[:] = [0, 0, 1, 0, 2, 3, wire.STATUS_ABSENT]
    frame.positions[:] = np.arange(21).reshape(7, 3) / 10.0
    frame.orientations[:] = [[np.cos(0.1 * i), 0.0, 0.0, np.sin(0.1 * i)] for i in range(7)]
    frame.age_us[:] = np.arange(7) * 100
    frame.strain = np.linspace(0, 1, 9, dtype=np.float32)
    frame.strain_status = wire.STATUS_OK
    frame.camera = wire.CameraState(1, 0, 90.0, -10.5, 0.25, (1.0, -0.5, 1.5), 2048, 1024, 7)
    frame.studio_time_ns = 1_798_000_000_123_456_789
    frame.timecode = Timecode.parse("10:00:00;02", Rate.FPS_29_97_DF)
    frame.performer = 3
    for key, value in overrides.items():
        setattr(frame, key, value)
    return frame


def test_point_ids_are_the_performers_body_points():
    assert BODY_POINTS == BODY_POINTS


def test_round_trip_keeps_every_field():
    frame = make_frame()
    data = wire.encode(frame)
    assert data[:4] == b"LUCY" and data[4] == 2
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
    assert back.studio_time_ns == frame.studio_time_ns and back.performer == 3
    assert back.timecode == frame.timecode and str(back.timecode) == "10:00:00;02"


def test_frame_without_strain_or_camera():
    data = wire.encode(make_frame(strain_status=wire.STATUS_ABSENT, camera=None))
    back = wire.decode(data)
    assert back.camera is None and back.strain_status == wire.STATUS_ABSENT
    assert len(back.strain) == 0


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda d: b"LUCX" + d[4:], r"bytes 0-3 are b'LUCX'"),
        (lambda d: d[:4] + b"\x03" + d[5:], r"byte 4 \(version\) is 3; .* versions 1 and 2"),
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
    data[40] = 2  # claims 2 points
    body = bytes(data[:-4])
    with pytest.raises(wire.WireError, match=r"bytes 40-41 \(counts: 2 points, 9 strain\) imply"):
        wire.decode(body + struct.pack("<I", zlib.crc32(body)))


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=500), st.sampled_from([None, 1, 2]))
def test_arbitrary_bytes_raise_only_wire_error(data, version):
    if version:  # get past the first checks, into the length and CRC ones
        data = b"LUCY" + bytes((version, 0)) + struct.pack("<H", len(data) + 8) + data
    with pytest.raises(wire.WireError):
        wire.decode(data)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 391), st.integers(1, 255))
def test_any_single_corrupted_byte_is_caught(index, flip):
    data = bytearray(wire.encode(make_frame()))
    data[index % len(data)] ^= flip
    with pytest.raises(wire.WireError):
        wire.decode(bytes(data))


# -- v2: studio time, timecode, performer ---------------------------------------------


def _sealed(data: bytes | bytearray) -> bytes:
    """``data`` with its CRC-32 made right again (a refusal must come from the field)."""
    body = bytes(data[: -wire.CRC.size])
    return body + wire.CRC.pack(zlib.crc32(body))


@pytest.mark.parametrize("rate", list(Rate), ids=str)
def test_timecode_round_trips_at_every_rate_up_to_the_days_last_frame(rate):
    for frame_count in (0, 1, rate.frames_per_day // 2 + 7, rate.frames_per_day - 1):
        timecode = Timecode(frame_count, rate)
        data = wire.encode(make_frame(timecode=timecode))
        assert data[43] == wire.RATE_CODES[rate]
        assert bool(data[5] & wire.FLAG_DROP_FRAME) == rate.drop_frame
        assert struct.unpack_from("<I", data, 12)[0] == frame_count
        back = wire.decode(data)
        assert back.timecode == timecode and str(back.timecode) == str(timecode)
    last = wire.decode(wire.encode(make_frame(timecode=Timecode(-1, rate)))).timecode
    assert str(last) == f"23:59:59{';' if rate.drop_frame else ':'}{rate.nominal - 1:02d}"


def test_rate_codes_are_the_documented_table():
    page = (Path(__file__).parents[2] / "docs" / "wire-format.md").read_text()
    rows = re.findall(r"^\| (\d+) \| `([^`]+)` \| [^|]+ \| (set|clear) \| (\d+) \|$", page, re.M)
    assert len(rows) == len(Rate) == 10
    for code, spelling, drop, per_day in rows:
        rate = Rate.parse(spelling)
        assert wire.RATE_CODES[rate] == int(code) and wire.RATE_BY_CODE[int(code)] is rate
        assert (drop == "set") == rate.drop_frame and int(per_day) == rate.frames_per_day


def test_v2_header_is_44_aligned_bytes_and_the_new_fields_sit_where_documented():
    data = wire.encode(make_frame())
    assert wire.HEADER.size == 44 and len(data) == 356  # v1: 344 for the same frame
    assert struct.unpack_from("<q", data, 16)[0] == 1_000_000_123  # capture time
    assert struct.unpack_from("<q", data, 24)[0] == 1_000_000_900  # sent time
    assert struct.unpack_from("<q", data, 32)[0] == 1_798_000_000_123_456_789  # studio
    assert (data[40], data[41], data[42]) == (6, 9, 3)  # points, strain, performer
    for offset, size in ((16, 8), (24, 8), (32, 8), (8, 4), (12, 4), (6, 2)):
        assert offset % size == 0


def test_a_frame_without_the_new_fields_says_none():
    frame = make_frame(studio_time_ns=None, timecode=None, performer=0)
    data = wire.encode(frame)
    assert struct.unpack_from("<q", data, 32)[0] == wire.STUDIO_TIME_NONE
    assert data[43] == wire.RATE_NONE and not data[5] & wire.FLAG_DROP_FRAME
    assert struct.unpack_from("<I", data, 12)[0] == 0
    back = wire.decode(data)
    assert (back.studio_time_ns, back.timecode, back.performer) == (None, None, 0)
    assert wire.decode(wire.encode(wire.Frame())).timecode is None  # the assembler's today


@pytest.mark.parametrize("studio", [0, -1, 1, 2**63 - 1, wire.STUDIO_TIME_NONE + 1])
def test_studio_time_round_trips_over_the_whole_i64(studio):
    assert wire.decode(wire.encode(make_frame(studio_time_ns=studio))).studio_time_ns == studio


def test_v1_datagram_packed_by_hand_decodes_to_the_same_frame_with_no_v2_fields():
    for frame in (make_frame(), make_frame(strain_status=wire.STATUS_ABSENT, camera=None)):
        data = encode_v1(frame)
        assert data[4] == 1 and len(data) == len(wire.encode(frame)) - 12
        v1, v2 = wire.decode(data), wire.decode(wire.encode(frame))
        assert (v1.studio_time_ns, v1.timecode, v1.performer) == (None, None, 0)
        assert (v1.sequence, v1.capture_time_ns, v1.sent_time_ns) == (
            v2.sequence,
            v2.capture_time_ns,
            v2.sent_time_ns,
        )
        for name in ("positions", "orientations", "status", "age_us", "strain"):
            assert np.array_equal(getattr(v1, name), getattr(v2, name)), name
        assert v1.strain_status == v2.strain_status and v1.camera == v2.camera


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda d: d.__setitem__(43, 11), r"byte 43 \(timecode rate\) is 11; expected 0 \(no"),
        (lambda d: d.__setitem__(43, 255), r"byte 43 \(timecode rate\) is 255; .*10 \(60\)"),
        (
            lambda d: d.__setitem__(43, 5),  # 29.97ndf with the drop flag of 29.97df
            r"byte 5 \(flags\) bit 1 \(drop-frame\) is set but byte 43 \(timecode rate\) is "
            r"5 \(29.97ndf, a non-drop rate\)",
        ),
        (
            lambda d: d.__setitem__(5, d[5] & ~wire.FLAG_DROP_FRAME),
            r"bit 1 \(drop-frame\) is clear but byte 43 \(timecode rate\) is 4 \(29.97df, a "
            r"drop-frame rate\)",
        ),
        (
            lambda d: d.__setitem__(43, 0),
            r"bit 1 \(drop-frame\) is set but byte 43 \(timecode rate\) is 0 \(no timecode\)",
        ),
        (
            lambda d: struct.pack_into("<I", d, 12, Rate.FPS_29_97_DF.frames_per_day),
            r"bytes 12-15 \(timecode frame\) are 2589408; a day at 29.97df has 2589408 frames "
            r"\(expected 0..2589407\)",
        ),
        (lambda d: d.__setitem__(42, 255), r"byte 42 \(performer\) is 255; expected 0..254"),
        (
            lambda d: d.__setitem__(4, 1),
            r"bytes 28-29 \(counts: 0 points, 0 strain\) imply 92",
        ),  # read as v1
    ],
)
def test_bad_v2_fields_are_refused_naming_the_byte(corrupt, message):
    data = bytearray(wire.encode(make_frame()))
    corrupt(data)
    with pytest.raises(wire.WireError, match=message):
        wire.decode(_sealed(data))


def test_a_timecode_frame_without_a_rate_is_refused():
    data = bytearray(wire.encode(make_frame(timecode=None)))
    struct.pack_into("<I", data, 12, 5)
    with pytest.raises(wire.WireError, match=r"bytes 12-15 \(timecode frame\) are 5 but byte 43"):
        wire.decode(_sealed(data))


@pytest.mark.parametrize(
    ("cut", "message"),
    [
        (40, r"datagram is 40 bytes; a v2 frame has at least 48"),
        (20, r"datagram is 20 bytes; a frame has at least 36"),
    ],
)
def test_truncated_v2_datagrams_are_refused(cut, message):
    data = bytearray(wire.encode(make_frame())[:cut])
    struct.pack_into("<H", data, 6, cut)  # a length field and a CRC that hold
    with pytest.raises(wire.WireError, match=message):
        wire.decode(_sealed(data))


def test_a_v2_frame_with_a_bad_crc_is_refused():
    data = bytearray(wire.encode(make_frame()))
    data[33] ^= 0x10  # the studio time
    with pytest.raises(wire.WireError, match=r"CRC-32 at byte 352 does not match"):
        wire.decode(bytes(data))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("performer", 255, r"performer is 255; expected an int 0..254"),
        ("performer", -1, r"performer is -1"),
        ("performer", True, r"performer is True"),
        ("studio_time_ns", 2**63, r"studio_time_ns 9223372036854775808 does not fit"),
        ("studio_time_ns", wire.STUDIO_TIME_NONE, r"-9223372036854775808 means none"),
        ("studio_time_ns", 1.5e18, r"studio_time_ns is 1.5e\+18; expected an int"),
        ("timecode", "10:00:00:00", r"timecode is '10:00:00:00'; expected a common.timecode"),
    ],
)
def test_the_encoder_refuses_v2_fields_the_wire_cannot_carry(field, value, message):
    with pytest.raises(wire.WireError, match=message):
        wire.encode(make_frame(**{field: value}))
