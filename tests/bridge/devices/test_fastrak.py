"""FASTRAK records byte for byte (PROTOCOLS.md examples), every output list, both formats,
inches and centimetres, and resynchronisation under fuzzing."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import fastrak
from lucy_live.common.rotation_floats import euler_deg_from_quat, quat_angle_deg

EXAMPLE_ASCII = b"01   12.50  -3.25   8.00  45.00 -10.00   0.00\r\n"


def test_example_ascii_record_decodes_to_the_documented_values():
    assert len(EXAMPLE_ASCII) == 47
    parser = fastrak.FastrakParser({1: fastrak.OutputList()}, binary=False, units="in")
    (record,) = parser.feed(EXAMPLE_ASCII)
    assert record.station == 1 and record.status == " "
    assert record.position == pytest.approx((12.5 * 0.0254, -3.25 * 0.0254, 8.0 * 0.0254))
    assert euler_deg_from_quat(record.orientation) == pytest.approx((45.0, -10.0, 0.0))
    assert parser.stats.errors == 0


def test_example_ascii_record_is_what_the_encoder_writes():
    encoded = fastrak.encode_record(
        1,
        fastrak.OutputList(),
        binary=False,
        position=(12.5, -3.25, 8.0),
        euler_deg=(45.0, -10.0, 0.0),
    )
    assert encoded == EXAMPLE_ASCII


def test_example_binary_record_is_32_bytes_and_decodes():
    expected = (
        b"01 "
        + struct.pack("<3f", 12.5, -3.25, 8.0)
        + struct.pack("<4f", 0.7071, 0.0, 0.0, 0.7071)
        + b" "
    )
    output_list = fastrak.OutputList((2, 11, 0))
    assert output_list.record_length(binary=True) == 32
    encoded = fastrak.encode_record(
        1,
        output_list,
        binary=True,
        position=(12.5, -3.25, 8.0),
        quaternion=(0.7071, 0.0, 0.0, 0.7071),
    )
    assert encoded == expected
    (record,) = fastrak.FastrakParser({1: output_list}, binary=True).feed(expected)
    assert record.position == pytest.approx((0.3175, -0.08255, 0.2032))
    assert quat_angle_deg(record.orientation, (math.sqrt(0.5), 0, 0, math.sqrt(0.5))) < 1e-3


def test_centimetres_scale_positions():
    output_list = fastrak.OutputList((2, 1))
    data = fastrak.encode_record(3, output_list, binary=False, position=(100.0, -50.0, 25.5))
    (record,) = fastrak.FastrakParser({3: output_list}, binary=False, units="cm").feed(data)
    assert record.station == 3
    assert record.position == pytest.approx((1.0, -0.5, 0.255))
    assert record.orientation is None


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize(
    "items", [(2, 4, 1), (2, 11, 1), (52, 61, 1), (54, 0, 2, 1), (11, 16, 1), (2, 11, 0)]
)
def test_every_output_list_round_trips(items, binary):
    output_list = fastrak.OutputList(items)
    q = tuple(v / math.sqrt(0.93) for v in (0.8, 0.2, -0.3, 0.4))
    data = fastrak.encode_record(
        2,
        output_list,
        binary=binary,
        position=(-10.25, 33.5, 7.0),
        euler_deg=euler_deg_from_quat(q),
        quaternion=q,
        status="B",
    )
    assert len(data) == output_list.record_length(binary)
    (record,) = fastrak.FastrakParser({2: output_list}, binary=binary).feed(data)
    assert record.status == "B"
    if 2 in items or 52 in items:
        assert record.position == pytest.approx(
            (-10.25 * 0.0254, 33.5 * 0.0254, 7.0 * 0.0254), abs=1e-6
        )
    assert quat_angle_deg(record.orientation, q) < 0.05


def test_unknown_output_list_item_names_it_and_the_known_ones():
    with pytest.raises(fastrak.FastrakError, match=r"item 3 is unknown; expected one of 0,1,2"):
        fastrak.OutputList.parse("2,3,1")
    with pytest.raises(fastrak.FastrakError, match="comma-separated"):
        fastrak.OutputList.parse("2;4")


def test_two_stations_with_different_lists_share_one_stream():
    lists = {1: fastrak.OutputList((2, 11, 1)), 2: fastrak.OutputList((2, 4, 1))}
    parser = fastrak.FastrakParser(lists, binary=True)
    data = b"".join(
        fastrak.encode_record(s, lists[s], binary=True, position=(s, 0, 0)) for s in (1, 2, 1, 2)
    )
    records = parser.feed(data)
    assert [r.station for r in records] == [1, 2, 1, 2]
    assert records[1].position[0] == pytest.approx(2 * 0.0254)


def test_station_not_configured_is_skipped_and_counted():
    output_list = fastrak.OutputList((2, 11, 1))
    parser = fastrak.FastrakParser({1: output_list}, binary=True)
    stray = fastrak.encode_record(4, output_list, binary=True)
    good = fastrak.encode_record(1, output_list, binary=True, position=(1, 2, 3))
    records = parser.feed(stray + good)
    assert [r.station for r in records] == [1]
    assert parser.stats.errors == 1 and parser.stats.bytes_skipped == len(stray)


def test_init_commands_set_units_format_lists_and_stream():
    commands = fastrak.init_commands(
        {1: fastrak.OutputList((2, 11, 1)), 2: fastrak.OutputList((2, 11, 1))},
        binary=True,
        units="cm",
    )
    assert commands[:3] == [b"c", b"u", b"f"]
    assert b"O1,2,11,1\r" in commands and b"l3,0\r" in commands and commands[-1] == b"C"
    parsed, rest = fastrak.parse_command_stream(b"".join(commands))
    assert rest == b""
    assert ("O", "2,2,11,1") in parsed and parsed[-1] == ("C", "")


coordinates = st.floats(min_value=-99.0, max_value=99.0, allow_nan=False)
unit_quaternions = (
    st.tuples(*[st.floats(-1, 1)] * 4)
    .filter(lambda q: sum(v * v for v in q) > 0.1)
    .map(lambda q: tuple(v / math.sqrt(sum(c * c for c in q)) for v in q))
)


@settings(max_examples=150, deadline=None)
@given(
    binary=st.booleans(),
    items=st.sampled_from([(2, 11, 1), (2, 4, 1), (52, 61, 0), (2, 11, 0)]),
    poses=st.lists(
        st.tuples(coordinates, coordinates, coordinates, unit_quaternions), min_size=3, max_size=8
    ),
    garbage=st.binary(max_size=80),
    garbage_at=st.integers(0, 7),
    cuts=st.lists(st.integers(0, 800), max_size=6),
)
def test_garbage_anywhere_costs_at_most_one_record(
    binary, items, poses, garbage, garbage_at, cuts, check_resync
):
    output_list = fastrak.OutputList(items)
    stations = {s: output_list for s in (1, 2, 3, 4)}
    # Each station keeps one pose: the stream is physically plausible, so whatever the
    # parser drops is the garbage's doing (a station jumping metres between two records
    # would be refused as implausible).
    poses = [poses[(i % 4) % len(poses)] for i in range(len(poses))]
    raw = [
        fastrak.encode_record(
            1 + i % 4,
            output_list,
            binary=binary,
            position=(x, y, z),
            quaternion=q,
            euler_deg=euler_deg_from_quat(q),
        )
        for i, (x, y, z, q) in enumerate(poses)
    ]
    expected = [(1 + i % 4, p[:3]) for i, p in enumerate(poses)]

    def same(got, want):
        return got.station == want[0] and got.position == pytest.approx(
            tuple(v * 0.0254 for v in want[1]), abs=0.006 * 0.0254 + 1e-9
        )

    parser = check_resync(
        lambda: fastrak.FastrakParser(stations, binary=binary),
        raw,
        expected,
        garbage,
        min(garbage_at, len(raw) - 1),
        cuts,
        same,
    )
    assert parser.pending_bytes <= output_list.record_length(binary)


@settings(max_examples=100, deadline=None)
@given(garbage=st.binary(min_size=1, max_size=60).filter(lambda b: b"0" not in b))
def test_each_run_of_garbage_counts_one_error(garbage):
    output_list = fastrak.OutputList((2, 11, 1))
    record = fastrak.encode_record(1, output_list, binary=False, position=(1, 2, 3))
    parser = fastrak.FastrakParser({1: output_list}, binary=False)
    records = parser.feed(record + garbage + record + garbage + record)
    assert len(records) == 3
    assert parser.stats.errors == 2
    assert parser.stats.bytes_skipped == 2 * len(garbage)


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=600), binary=st.booleans())
def test_arbitrary_bytes_never_raise_and_the_buffer_stays_bounded(data, binary):
    output_list = fastrak.OutputList((2, 4, 1))
    parser = fastrak.FastrakParser({1: output_list, 2: output_list}, binary=binary)
    for start in range(0, len(data), 37):
        parser.feed(data[start : start + 37])
    assert parser.pending_bytes < output_list.record_length(binary)
    assert parser.stats.bytes_seen == len(data)


@pytest.mark.parametrize("binary", [False, True])
def test_physically_impossible_records_are_rejected_and_counted(binary):
    quaternion_list = fastrak.OutputList((2, 11, 1))
    parser = fastrak.FastrakParser({1: quaternion_list}, binary=binary)
    not_unit = fastrak.encode_record(1, quaternion_list, binary=binary, quaternion=(0.5, 0, 0, 0))
    good = fastrak.encode_record(1, quaternion_list, binary=binary)
    assert len(parser.feed(not_unit + good)) == 1 and parser.stats.errors == 1
    euler_list = fastrak.OutputList((4, 1))
    parser = fastrak.FastrakParser({1: euler_list}, binary=binary)
    assert (
        parser.feed(fastrak.encode_record(1, euler_list, binary=binary, euler_deg=(0.0, 95.0, 0.0)))
        == []
    )


@pytest.mark.parametrize("ending", [b"\r", b"\n", b"\r\n"])
def test_parameter_commands_end_with_cr_lf_or_crlf(ending):
    stream = b"f" + b"O1,2,11,1" + ending + b"l2,0" + ending + b"C"
    commands, rest = fastrak.parse_command_stream(stream)
    assert commands == [("f", ""), ("O", "1,2,11,1"), ("l", "2,0"), ("C", "")]
    assert rest == b""


def test_a_partial_or_unknown_command_is_an_error_and_never_holds_up_the_next():
    # The issue: one unterminated command blocked every later one.
    commands, rest = fastrak.parse_command_stream(b"O1,2,11Cl1,1\rXc")
    assert commands == [("E", "O1,2,11"), ("C", ""), ("l", "1,1"), ("E", "'X'"), ("c", "")]
    assert rest == b""
    commands, rest = fastrak.parse_command_stream(b"CO1,2,1")  # may still be coming
    assert commands == [("C", "")] and rest == b"O1,2,1"
