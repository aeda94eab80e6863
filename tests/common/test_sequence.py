"""SequenceCounter: every frame is counted exactly once, gaps are lost until filled, the
numbers wrap at 2^32, and a restarted bridge starts a new stream."""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lucy_live.common.sequence import SEQUENCE_MODULUS, Arrival, SequenceCounter

SPACING_NS = 10_000_000


def feed(counter: SequenceCounter, sequences, base_ns: int = 0) -> list[Arrival]:
    """Feed numbers whose capture times follow their order in the stream (as the bridge
    stamps them): capture = base + number * spacing."""
    return [counter.classify(s, base_ns + s * SPACING_NS)[0] for s in sequences]


def test_gaps_late_fills_and_duplicates_are_counted_exactly():
    counter = SequenceCounter()
    kinds = feed(counter, [0, 1, 2, 5, 3, 3, 9, 8, 9, 1])
    assert kinds == [
        Arrival.NEWEST,
        Arrival.NEWEST,
        Arrival.NEWEST,
        Arrival.NEWEST,  # skips 3 and 4
        Arrival.LATE,  # fills 3
        Arrival.REPEATED,  # 3 again: a duplicate, not late, refunds nothing
        Arrival.NEWEST,  # skips 6, 7, 8
        Arrival.LATE,  # fills 8
        Arrival.REPEATED,
        Arrival.REPEATED,  # an old duplicate within the window
    ]
    assert (counter.in_order, counter.late, counter.repeated, counter.too_old) == (5, 2, 3, 0)
    assert counter.lost == 3  # 4, 6, 7 never arrived


def test_numbers_wrap_at_two_to_the_32():
    counter = SequenceCounter()
    start = SEQUENCE_MODULUS - 2
    stream = [start, start + 1, start + 2, start + 4, start + 3]  # ..., 0, 2, then 1 late
    results = [counter.classify(n % SEQUENCE_MODULUS, n * SPACING_NS) for n in stream]
    assert [r[0] for r in results] == [Arrival.NEWEST] * 4 + [Arrival.LATE]
    assert [r[1] for r in results] == stream  # unwrapped: keeps increasing past 2^32
    assert counter.lost == 0 and counter.late == 1


def test_a_bridge_restart_starts_a_new_stream_instead_of_counting_late():
    counter = SequenceCounter()
    feed(counter, range(100))
    later = 100 * SPACING_NS + 5 * 1_000_000_000  # the new bridge's clock is later
    kinds = feed(counter, range(10), base_ns=later)
    assert kinds[0] is Arrival.RESTART
    assert kinds[1:] == [Arrival.NEWEST] * 9
    assert counter.restarts == 1 and counter.late == 0 and counter.repeated == 0
    assert counter.in_order == 110 and counter.lost == 0


def test_a_restart_is_seen_by_send_time_when_capture_times_ran_ahead():
    """A speed=max source stamps capture times ahead of the clock; the bridge started
    after it captures "earlier" but sends later."""
    counter = SequenceCounter()
    for k in range(100):  # captured far ahead, sent now
        counter.classify(k, 10**12 + k * SPACING_NS, 1_000 + k)
    kind, unwrapped, _ = counter.classify(0, 5 * SPACING_NS, 2_000)
    assert (kind, unwrapped, counter.restarts) == (Arrival.RESTART, 0, 1)
    assert counter.classify(0, 5 * SPACING_NS, 2_000)[0] is Arrival.REPEATED  # same bytes
    assert counter.classify(1, 6 * SPACING_NS, 2_001)[0] is Arrival.NEWEST


def test_a_bridge_on_a_rebooted_pc_starts_a_new_stream_after_one_suspect_frame():
    """A rebooted PC's monotonic clock starts again near 0: the new bridge's numbers and
    both its times are behind the old stream's. Its first frame is a suspect (a lone
    old datagram looks the same), the next one, following it, starts the new stream;
    without this its frames counted as repeats until their numbers passed the old ones."""
    counter = SequenceCounter()
    uptime = 10 * 86_400 * 10**9  # the old PC had been up ten days
    for k in range(100):
        counter.classify(k, uptime + k * SPACING_NS, uptime + k * SPACING_NS + 1_000)
    booted = 40 * 10**9  # the bridge starts 40 s after the reboot
    kinds = [
        counter.classify(k, booted + k * SPACING_NS, booted + k * SPACING_NS + 1_000)[0]
        for k in range(5)
    ]
    assert kinds == [Arrival.SUSPECT, Arrival.RESTART] + [Arrival.NEWEST] * 3
    assert (counter.suspect, counter.restarts, counter.repeated, counter.lost) == (1, 1, 0, 0)
    assert counter.newest == 4


def test_a_lone_datagram_far_behind_on_both_clocks_changes_nothing():
    counter = SequenceCounter()
    base = 10**13
    for k in range(50):
        counter.classify(k, base + k * SPACING_NS, base + k * SPACING_NS)
    assert counter.classify(3, 10**9, 10**9)[0] is Arrival.SUSPECT  # an old forgery
    assert counter.classify(50, base + 50 * SPACING_NS, base + 50 * SPACING_NS)[0] is (
        Arrival.NEWEST
    )
    assert (counter.restarts, counter.in_order, counter.suspect) == (0, 51, 1)
    # A late frame is behind by milliseconds, not by the time jump: still late.
    counter.classify(52, base + 52 * SPACING_NS, base + 52 * SPACING_NS)
    assert counter.classify(51, base + 51 * SPACING_NS, base + 51 * SPACING_NS)[0] is (Arrival.LATE)


def test_too_far_back_or_before_the_first_frame_is_too_old():
    counter = SequenceCounter(window=16)
    feed(counter, [10, 11, 40])  # skips 12..39; only the last 16 stay fillable
    assert counter.lost == 28
    kinds = feed(counter, [12, 9, 30, 24, 23])
    assert kinds == [Arrival.TOO_OLD, Arrival.TOO_OLD, Arrival.LATE, Arrival.LATE, Arrival.TOO_OLD]
    assert counter.too_old == 3 and counter.late == 2
    assert counter.lost == 26  # the too-old gaps stay lost: they cannot be told apart


@given(
    count=st.integers(1, 300),
    drop=st.floats(0.0, 0.5),
    duplicate=st.floats(0.0, 0.3),
    swaps=st.integers(0, 50),
    seed=st.integers(0, 2**32 - 1),
    start=st.integers(0, SEQUENCE_MODULUS - 1),
)
def test_every_frame_counts_once_and_lost_is_what_never_arrived(
    count, drop, duplicate, swaps, seed, start
):
    """Against a model: with drops, duplicates and local reordering (within the window),
    lost is exactly the numbers between the first and newest received that never came."""
    rng = random.Random(seed)
    stream = []
    for k in range(count):
        if k and rng.random() < drop:
            continue
        stream.append(k)
        if rng.random() < duplicate:
            stream.append(k)
    for _ in range(swaps):  # neighbours swapped: reordering by a few positions
        if len(stream) > 2:
            i = rng.randrange(1, len(stream) - 1)
            stream[i], stream[i + 1] = stream[i + 1], stream[i]
    counter = SequenceCounter(window=4096)
    for k in stream:
        counter.classify((start + k) % SEQUENCE_MODULUS, k * SPACING_NS)
    first = stream[0]
    newest = max(stream)
    distinct = {k for k in stream if k >= first}
    before_first = {k for k in stream if k < first}
    assert counter.in_order + counter.late + counter.repeated + counter.too_old == len(stream)
    assert counter.lost == (newest - first + 1) - len(distinct)
    assert counter.in_order + counter.late == len(distinct)
    assert counter.too_old == sum(1 for k in stream if k in before_first)
    assert counter.restarts == 0


def test_window_must_be_positive():
    with pytest.raises(ValueError, match="window"):
        SequenceCounter(window=0)


def test_sequence_counter_counts_gaps_late_and_repeats_across_wrap():
    # Formerly the test of wire.SequenceTracker (the monitor's counter), whose place
    # this counter took: the same sequence, the same counts.
    counter = SequenceCounter()
    shown = [
        counter.classify(s, 0)[0] is Arrival.NEWEST for s in [0xFFFFFFFE, 0xFFFFFFFF, 2, 1, 2, 3]
    ]
    assert shown == [True, True, True, False, False, True]
    assert counter.late == 1 and counter.repeated == 1 and counter.lost == 1
