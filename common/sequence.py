"""Exact accounting of 32-bit frame sequence numbers: every frame is exactly one of
newest, late, repeated or too old, and a gap is lost until a late frame fills it.

The one sequence counter of the project (the add-on's receiver and ``lucy-bridge
monitor`` both count with it). A counter that only remembers the newest number gets two
things wrong: a duplicate of an old frame counts as late and wrongly refunds a lost one,
and a restarted bridge (numbers starting again at 0) makes every frame "late". A
receiver must count exactly and survive the operator restarting the bridge, so this
counter remembers the gaps of the last ``window`` sequence numbers.
"""

from __future__ import annotations

import enum
from typing import Final

from .plausibility import MAX_SEQUENCE_JUMP, MAX_TIME_JUMP_NS

SEQUENCE_MODULUS: Final = 1 << 32
_HALF: Final = 1 << 31
DEFAULT_WINDOW: Final = 4096


class Arrival(enum.Enum):
    """What one frame's sequence number turned out to be."""

    NEWEST = "newest"  # newer than every frame so far (the first frame too)
    LATE = "late"  # arrived after a newer one and filled a gap: it was counted lost
    REPEATED = "repeated"  # a sequence number already received (a duplicate datagram)
    TOO_OLD = "too_old"  # behind, but further back than the window or the first frame
    RESTART = "restart"  # a new stream: sequence behind but capture time ahead
    SUSPECT = "suspect"  # beyond plausibility (a jump far ahead): held, not yet believed


class SequenceCounter:
    """Classifies sequence numbers (wrapping at 2^32) and keeps exact totals.

    Invariants, per stream (between restarts): ``newest - first + 1 == in_order + late +
    lost`` where ``in_order`` counts NEWEST frames, and every frame fed is counted in
    exactly one of ``in_order``, ``late``, ``repeated``, ``too_old``, ``suspect`` (a
    RESTART frame counts in ``in_order`` and ``restarts``). ``lost`` is sequence numbers
    skipped and not (yet) filled; a gap more than ``window`` numbers behind the newest
    frame is final.

    A bridge that restarts numbers its frames from 0 again, and its send times
    (``time.monotonic_ns()`` read just before ``sendto``) keep increasing; so do its
    capture times, except from a ``speed=max`` source or a ``replay --speed 0``, whose
    capture times run ahead of the clock. So a frame whose number is not ahead of the
    newest but whose send time or capture time is later than the newest frame's starts a
    new stream (:attr:`Arrival.RESTART`) instead of counting as late or repeated. A
    genuinely late or repeated datagram always has older or equal times, because the
    bridge stamps and sends frames in sequence order (a duplicate is the same bytes).

    One datagram must not capture the stream: a frame whose number jumps further ahead
    than :data:`~.plausibility.MAX_SEQUENCE_JUMP` (or the window, if larger), or whose
    capture or send time runs more than :data:`~.plausibility.MAX_TIME_JUMP_NS` ahead
    of the newest frame's (or behind it, with the other time not later), is
    :attr:`Arrival.SUSPECT`: counted in :attr:`suspect`, changing nothing else. Only the
    one newest suspect is remembered (bounded memory under a flood); when the next
    suspect follows it (its number 1 to the window ahead, its times no earlier and at
    most the time jump later), the two are a real jump (a bridge back after a long
    outage, a clock stepped, a bridge PC rebooted: its monotonic clock starts again near
    0, so both its times are far behind the old stream's) and that frame starts a new
    stream (:attr:`Arrival.RESTART`; nothing is counted lost for the jump). So :attr:`lost`
    grows by at most :data:`~.plausibility.MAX_SEQUENCE_JUMP` per frame.
    """

    def __init__(self, window: int = DEFAULT_WINDOW) -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1 sequence number, got {window}")
        self.window = window
        self.first: int | None = None  # unwrapped number of the stream's first frame
        self.newest: int | None = None  # unwrapped number of the newest frame
        self.newest_capture_ns = 0
        self.newest_sent_ns = 0
        # Gaps within the window, oldest first (a dict keeps insertion order, and numbers
        # are only ever added above every number already in it).
        self._missing: dict[int, None] = {}
        self.in_order = 0
        self.late = 0
        self.repeated = 0
        self.too_old = 0
        self.lost = 0
        self.restarts = 0
        self.suspect = 0
        self.max_jump = max(window, MAX_SEQUENCE_JUMP)
        self._suspect: tuple[int, int, int] | None = None  # (number, capture, sent)

    @property
    def gaps_waiting(self) -> int:
        """Sequence numbers missing within the window, that a late frame may still
        fill; never more than :attr:`window`."""
        return len(self._missing)

    def classify(
        self, sequence: int, capture_time_ns: int, sent_time_ns: int = 0
    ) -> tuple[Arrival, int, int]:
        """Count one frame: returns (arrival kind, its unwrapped number, numbers skipped).

        ``capture_time_ns`` and ``sent_time_ns`` are the frame's wire times (bridge clock);
        they only serve to tell a restarted bridge from late or repeated datagrams.

        The unwrapped number increases without wrapping within a stream (it restarts
        from the raw number after a :attr:`Arrival.RESTART`); "skipped" is how many
        sequence numbers a NEWEST frame jumped over (added to :attr:`lost`).
        """
        sequence &= SEQUENCE_MODULUS - 1
        if self.newest is None:
            self._begin(sequence, capture_time_ns, sent_time_ns)
            return Arrival.NEWEST, sequence, 0
        delta = (sequence - self.newest) & (SEQUENCE_MODULUS - 1)
        if delta >= _HALF:
            delta -= SEQUENCE_MODULUS
        unwrapped = self.newest + delta
        if self._jumped(delta, capture_time_ns, sent_time_ns):
            return self._suspected(sequence, capture_time_ns, sent_time_ns)
        self._suspect = None
        if delta > 0:
            skipped = delta - 1
            self.lost += skipped
            lowest_kept = unwrapped - self.window
            for number in range(max(self.newest + 1, lowest_kept), unwrapped):
                self._missing[number] = None
            self.newest = unwrapped
            self.newest_capture_ns = capture_time_ns
            self.newest_sent_ns = sent_time_ns
            self.in_order += 1
            self._forget_below(lowest_kept)
            return Arrival.NEWEST, unwrapped, skipped
        if capture_time_ns > self.newest_capture_ns or sent_time_ns > self.newest_sent_ns:
            self.restarts += 1
            self._begin(sequence, capture_time_ns, sent_time_ns)
            return Arrival.RESTART, sequence, 0
        if delta == 0:
            self.repeated += 1
            return Arrival.REPEATED, unwrapped, 0
        if unwrapped in self._missing:
            del self._missing[unwrapped]
            self.lost -= 1
            self.late += 1
            return Arrival.LATE, unwrapped, 0
        if unwrapped < self.first or unwrapped < self.newest - self.window:
            self.too_old += 1
            return Arrival.TOO_OLD, unwrapped, 0
        self.repeated += 1
        return Arrival.REPEATED, unwrapped, 0

    def _jumped(self, delta: int, capture_time_ns: int, sent_time_ns: int) -> bool:
        """Whether a frame ``delta`` numbers from the newest, with these times, jumps
        beyond plausibility (see the class docstring)."""
        capture_step = capture_time_ns - self.newest_capture_ns
        sent_step = sent_time_ns - self.newest_sent_ns
        # Far behind on both clocks (neither later: a later one is the restart rule's).
        behind = max(capture_step, sent_step) <= 0 and min(capture_step, sent_step) < (
            -MAX_TIME_JUMP_NS
        )
        return (
            delta > self.max_jump
            or capture_step > MAX_TIME_JUMP_NS
            or sent_step > MAX_TIME_JUMP_NS
            or behind
        )

    def _suspected(
        self, sequence: int, capture_time_ns: int, sent_time_ns: int
    ) -> tuple[Arrival, int, int]:
        """A suspect frame: held (the newest one only), or, when it follows the held
        one, the start of a new stream."""
        held, self._suspect = self._suspect, (sequence, capture_time_ns, sent_time_ns)
        if held is not None:
            number, capture, sent = held
            ahead = (sequence - number) & (SEQUENCE_MODULUS - 1)
            if (
                1 <= ahead <= self.window
                and 0 <= capture_time_ns - capture <= MAX_TIME_JUMP_NS
                and 0 <= sent_time_ns - sent <= MAX_TIME_JUMP_NS
            ):
                self._suspect = None
                self.restarts += 1
                self._begin(sequence, capture_time_ns, sent_time_ns)
                return Arrival.RESTART, sequence, 0
        self.suspect += 1
        return Arrival.SUSPECT, sequence, 0

    def _begin(self, sequence: int, capture_time_ns: int, sent_time_ns: int) -> None:
        self.first = self.newest = sequence
        self.newest_capture_ns = capture_time_ns
        self.newest_sent_ns = sent_time_ns
        self._missing.clear()
        self.in_order += 1

    def _forget_below(self, lowest_kept: int) -> None:
        missing = self._missing
        while missing:
            oldest = next(iter(missing))
            if oldest >= lowest_kept:
                break
            del missing[oldest]
