"""One-bit flips in a FASTRAK record's Euler floats (issue 21): a flip that changes an
angle by less than the 90-degree per-record limit passed (18 of 54 damaged records reached
the take, up to 30 degrees off). The record itself says when both Euler angles and the
quaternion are listed (they must agree), and the limit per record follows the station's
record rate (120 Hz shared by the active stations)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from lucy_live.bridge.devices import fastrak
from lucy_live.bridge.emulators.serial_devices import FastrakEmulator
from lucy_live.bridge.motion import open_motion

MOTION = "sim://calisthenics?height=1.8&seed=5&speed=max"
CYCLES = 400


def _angle_deg(a, b) -> float:
    dot = min(1.0, abs(sum(x * y for x, y in zip(a, b, strict=True))))
    return math.degrees(2.0 * math.acos(dot))


def _setup(items: tuple[int, ...], stations: int):
    lists = {s: fastrak.OutputList(items) for s in range(1, stations + 1)}
    emulator = FastrakEmulator(None, open_motion(MOTION), list(range(stations)))
    emulator.power_on()
    emulator.on_host_bytes(b"".join(fastrak.init_commands(lists, binary=True, units="in")))
    return emulator, lambda: fastrak.FastrakParser(lists, binary=True)


def _flipped_records(items, stations, every: int, seed: int, floats: int = 3):
    """(clean record, damaged record) pairs: every ``every``-th record has one random
    bit of its first ``floats`` orientation floats flipped (after the position's 12
    bytes: the Euler angles, then the quaternion when listed)."""
    emulator, make_parser = _setup(items, stations)
    rng = np.random.default_rng(seed)
    length = fastrak.OutputList(items).record_length(True)
    euler_at = 3 + 12
    pairs = []
    for k in range(CYCLES):
        cycle = emulator.cycle(k)
        for start in range(0, len(cycle), length):
            record = bytearray(cycle[start : start + length])
            damaged = bytes(record)
            if len(pairs) % every == 0:
                bit = int(rng.integers(0, 32 * floats))
                record[euler_at + bit // 8] ^= 1 << (bit % 8)
                damaged = bytes(record)
            pairs.append((cycle[start : start + length], damaged))
    return pairs, make_parser


def _through(pairs, make_parser):
    """Each damaged record fed alone, with what came out of it beside its truth."""
    parser, truth_parser = make_parser(), make_parser()
    out = []
    for clean, damaged in pairs:
        (truth,) = truth_parser.feed(clean)
        for record in parser.feed(damaged):
            out.append((truth, record, clean != damaged))
    return parser, out


def test_a_flip_in_the_orientation_of_a_record_listing_euler_and_quaternion_never_passes():
    # Both listed: a flip in either that leaves the quaternion a unit one is seen by the
    # two disagreeing (before: a flipped quaternion passed up to the unit tolerance).
    pairs, make_parser = _flipped_records((2, 4, 11, 1), 4, every=3, seed=21, floats=7)
    parser, out = _through(pairs, make_parser)
    damaged = sum(clean != bad for clean, bad in pairs)
    assert damaged > 500
    worst = max(_angle_deg(t.orientation, r.orientation) for t, r, _ in out)
    assert worst <= fastrak.EULER_AGREEMENT_DEG, worst
    assert parser.stats.details["Euler angles and quaternion disagree"] > 0.1 * damaged
    # Only damaged records are refused; every clean one comes out.
    assert sum(1 for _, _, was_damaged in out if not was_damaged) == len(pairs) - damaged


def test_a_flip_under_90_degrees_is_refused_by_the_rate_aware_limit():
    # Euler angles only: one station has 120 records a second, so a record may turn at
    # most MAX_TURN_DEG_PER_S / 120 from the one before.
    pairs, make_parser = _flipped_records((2, 4, 1), 1, every=4, seed=22)
    parser, out = _through(pairs, make_parser)
    limit = fastrak.LIMITS.max_turn_deg_per_s / fastrak.RECORDS_PER_S
    errors = [_angle_deg(t.orientation, r.orientation) for t, r, _ in out]
    assert max(errors) <= limit + 1.0, max(errors)
    assert parser.stats.details["jump between consecutive records"] > 0
    clean = sum(1 for c, b in pairs if c == b)
    assert sum(1 for _, _, was_damaged in out if not was_damaged) == clean


@pytest.mark.parametrize("stations", [1, 2, 3, 4])
def test_the_clean_fastest_motion_passes_at_every_station_count(stations):
    emulator, make_parser = _setup((2, 4, 11, 1), stations)
    parser = make_parser()
    records = [r for k in range(CYCLES) for r in parser.feed(emulator.cycle(k))]
    assert len(records) == CYCLES * stations
    assert (parser.stats.errors, parser.stats.rejected) == (0, 0)
    assert parser.record_rate_hz == pytest.approx(fastrak.RECORDS_PER_S / stations)


def test_ascii_euler_and_quaternion_agree_within_their_printed_precision():
    emulator = FastrakEmulator(None, open_motion(MOTION), [0, 1, 2, 3])
    emulator.power_on()
    lists = {s: fastrak.OutputList((2, 4, 11, 1)) for s in (1, 2, 3, 4)}
    emulator.on_host_bytes(b"".join(fastrak.init_commands(lists, binary=False, units="in")))
    parser = fastrak.FastrakParser(lists, binary=False)
    records = [r for k in range(CYCLES) for r in parser.feed(emulator.cycle(k))]
    assert len(records) == 4 * CYCLES and parser.stats.rejected == 0


def test_a_record_whose_euler_and_quaternion_disagree_is_refused_and_counted():
    parser = fastrak.FastrakParser({1: fastrak.OutputList((2, 4, 11, 1))}, binary=True)
    good = fastrak.encode_record(
        1,
        fastrak.OutputList((2, 4, 11, 1)),
        binary=True,
        position=(10.0, 0.0, 5.0),
        euler_deg=(30.0, 0.0, 0.0),
        quaternion=(math.cos(math.radians(15)), 0.0, 0.0, math.sin(math.radians(15))),
    )
    assert len(parser.feed(good)) == 1
    bad = bytearray(good)
    struct.pack_into("<f", bad, 15, 40.0)  # azimuth 30 -> 40 degrees: under 90, one record
    assert parser.feed(bytes(bad)) == []
    assert parser.stats.details["Euler angles and quaternion disagree"] == 1
