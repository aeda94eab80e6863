"""The studio clock of a running bridge: every frame's studio time and SMPTE timecode.

A frame is stamped, as before, with the bridge's monotonic capture time
(``time.monotonic_ns()``, ``Frame.capture_time_ns``: what the add-on aligns by). The studio
clock maps that instant to two more things (``Frame.studio_time_ns``, ``Frame.timecode``):

- **Studio time**: nanoseconds since the Unix epoch on the system realtime clock
  (``time.time_ns()``), which the operating system keeps on PTP or NTP, so every machine
  of the studio agrees on it. ``studio = monotonic + offset``; the offset is measured with
  paired clock reads (monotonic, realtime, monotonic), the tightest of
  :data:`OFFSET_PAIRS` pairs taken, and measured again every :data:`REMEASURE_NS` of
  capture time. Error bound: half the tightest pair's width (:attr:`ClockOffset.error_ns`,
  typically well under a microsecond), plus whatever the OS steps the realtime clock by
  between two measurements (a step shows at the next one, within a second; slewing
  moves both clocks alike on Linux and costs nothing), plus the realtime clock's own
  error against the studio's PTP/NTP master (the OS's business).
- **Timecode** (:class:`~lucy_live.common.timecode.Timecode` at the studio's rate), by
  the source:

  - ``time-of-day`` (the default): the frame containing the capture instant's **local**
    time of day, what a house clock on the wall shows: the studio time plus the system's
    UTC offset at that instant (``time.localtime().tm_gmtoff``, so daylight saving time is
    followed). Every machine on PTP/NTP in the same time zone agrees. (UTC would agree
    across time zones, but a studio's slates, logs and house clocks are local.)
  - ``free-run``: counting from a preset start timecode at the exact rate from the moment
    the bridge starts (its :attr:`StudioClock.origin_ns`, monotonic), wrapping at
    midnight: ``start + floor((capture - origin) * rate)``. Counted on the monotonic
    clock, so a step of the realtime clock never moves it.

  A virtual performer at ``speed=max`` stamps its own performance time (it runs faster
  than real time): its frames count that time from the start timecode (free-run, or
  ``00:00:00:00`` under ``time-of-day``), ``start + floor(performance time * rate)``,
  so the same take gets the same timecodes every time (:meth:`StudioClock.performance`).
  Its studio time is its (virtual) capture time mapped like any other, so it runs ahead
  of the wall as the performance does.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..common.timecode import NS_PER_DAY, NS_PER_SECOND, FrameGrid, Rate, Timecode, TimecodeError

TIME_OF_DAY = "time-of-day"
FREE_RUN = "free-run"
SOURCES = (TIME_OF_DAY, FREE_RUN)
DEFAULT_RATE = Rate.FPS_30
OFFSET_PAIRS = 5  # paired reads per offset measurement; the tightest is kept
REMEASURE_NS = NS_PER_SECOND  # capture time (ns) between offset measurements
PERFORMANCE_EPSILON = 1e-6  # frames: a float k / rate_hz this close below a frame is on it


def rate_for_hz(rate_hz: float) -> Rate:
    """The timecode rate of a studio frame rate (frames/s) when it is one of the ten (24,
    25, 30, 50, 60 exactly; 23.976, 29.97 and 59.94 to 0.001 frames/s, the last two as
    non-drop, as a bare ``29.97`` is), else :data:`DEFAULT_RATE` (30)."""
    for rate in Rate:
        if not rate.drop_frame and abs(float(rate.fps) - rate_hz) < 0.0006:
            return rate
    return DEFAULT_RATE


@dataclass(frozen=True)
class TimecodeConfig:
    """The studio's ``[timecode]`` table, checked. ``start`` is required for ``free-run``;
    under ``time-of-day`` it is None."""

    rate: Rate = DEFAULT_RATE
    source: str = TIME_OF_DAY
    start: Timecode | None = None

    def __post_init__(self):
        if self.source not in SOURCES:
            raise TimecodeError(f"source {self.source!r} is unknown: expected one of {SOURCES}")
        if self.source == FREE_RUN and self.start is None:
            raise TimecodeError("free-run needs a start timecode (HH:MM:SS:FF)")
        if self.start is not None and self.start.rate is not self.rate:
            raise TimecodeError(f"start {self.start} is at {self.start.rate}, not {self.rate}")

    @property
    def performance_start(self) -> Timecode:
        """Where a ``speed=max`` performance's timecodes start: the start, or midnight."""
        return self.start if self.start is not None else Timecode(0, self.rate)

    def to_json(self) -> dict:
        return {
            "rate": self.rate.spelling,
            "source": self.source,
            "start": None if self.start is None else str(self.start),
        }


def free_run(rate: Rate, start: str) -> TimecodeConfig:
    """Free-run from the label ``start`` at ``rate`` (a TimecodeError names the label)."""
    return TimecodeConfig(rate, FREE_RUN, Timecode.parse(start, rate))


class ClockOffset:
    """``realtime - monotonic`` (ns), measured with paired reads: the monotonic clock read
    before and after one realtime read; the pair's midpoint stands for the realtime read,
    so the error is at most half the pair's width. The tightest of ``pairs`` is kept."""

    def __init__(self, pairs: int = OFFSET_PAIRS) -> None:
        self.pairs = pairs
        self.offset_ns = 0
        self.error_ns = 0  # half the width of the pair used: the offset's error bound
        self.measured_at_ns = 0  # monotonic ns of the measurement
        self.measurements = 0
        self.measure()

    def measure(self) -> int:
        best_width = None
        for _ in range(self.pairs):
            before = time.monotonic_ns()
            realtime = time.time_ns()
            after = time.monotonic_ns()
            width = after - before
            if best_width is None or width < best_width:
                best_width = width
                self.offset_ns = realtime - (before + after) // 2
                self.measured_at_ns = after
        self.error_ns = (best_width + 1) // 2
        self.measurements += 1
        return self.offset_ns


def local_time_of_day_ns(unix_ns: int) -> int:
    """``unix_ns`` moved by the system's UTC offset at that instant (ns): its local wall
    time as nanoseconds since the epoch, whose remainder modulo a day is the time of day."""
    return unix_ns + time.localtime(unix_ns // NS_PER_SECOND).tm_gmtoff * NS_PER_SECOND


class StudioClock:
    """Maps the bridge's monotonic capture times (ns) to studio time (ns since the Unix
    epoch) and :class:`Timecode` per ``config``. ``origin_ns``: the monotonic instant the
    bridge started, where ``free-run`` counts from (and a ``speed=max`` performance's
    time 0). Not thread-safe: the bridge stamps frames under its emit lock."""

    def __init__(self, config: TimecodeConfig, origin_ns: int | None = None) -> None:
        self.config = config
        self.rate = config.rate
        self.origin_ns = time.monotonic_ns() if origin_ns is None else origin_ns
        self.offset = ClockOffset()
        self._fps = self.rate.fps.numerator / self.rate.fps.denominator
        # Free run counts monotonic time from origin_ns; on the studio time line that is
        # the origin's studio instant as measured now, fixed, so the grid every receiver
        # is told never moves by a re-measured offset's microseconds.
        self._free_run_anchor_ns = self.origin_ns + self.offset.offset_ns

    def studio_ns(self, capture_ns: int) -> int:
        """The studio time (ns since the Unix epoch) of monotonic instant ``capture_ns``."""
        if abs(capture_ns - self.offset.measured_at_ns) >= REMEASURE_NS:
            self.offset.measure()
        return capture_ns + self.offset.offset_ns

    def timecode(self, capture_ns: int, studio_ns: int | None = None) -> Timecode:
        """The timecode of the frame containing monotonic instant ``capture_ns``
        (``studio_ns``: its studio time, when already known)."""
        if self.config.source == FREE_RUN:
            return self.config.start + self.rate.frame_at_ns(capture_ns - self.origin_ns)
        if studio_ns is None:
            studio_ns = self.studio_ns(capture_ns)
        return Timecode.from_unix_ns(local_time_of_day_ns(studio_ns), self.rate)

    def stamp(self, capture_ns: int) -> tuple[int, Timecode]:
        """``(studio ns since the Unix epoch, timecode)`` of a frame captured at monotonic
        ``capture_ns``."""
        studio_ns = self.studio_ns(capture_ns)
        return studio_ns, self.timecode(capture_ns, studio_ns)

    def performance(self, time_s: float) -> Timecode:
        """The timecode of a ``speed=max`` performance's frame at ``time_s`` seconds of its
        own time: ``start + floor(time_s * rate)``. The performance samples at ``k /
        rate_hz``, which a float holds to about 1e-16 relative: a product within
        :data:`PERFORMANCE_EPSILON` frames below a whole frame is taken as on it, so a
        sample on a frame boundary is in the frame it starts, not the one before."""
        frames = math.floor(time_s * self._fps + PERFORMANCE_EPSILON)
        return self.config.performance_start + frames

    def grid(self, studio_now_ns: int | None = None) -> FrameGrid:
        """The studio's frame clock (:class:`FrameGrid`) receivers lock their ticks to:
        free run, the start timecode's frame at the instant the bridge started; time of
        day, frame 0 at the local midnight of ``studio_now_ns`` (default now), the grid
        :meth:`timecode` labels frames on."""
        if self.config.source == FREE_RUN:
            return FrameGrid(self.rate, self._free_run_anchor_ns, self.config.start.frame)
        studio_now_ns = time.time_ns() if studio_now_ns is None else studio_now_ns
        midnight = studio_now_ns - local_time_of_day_ns(studio_now_ns) % NS_PER_DAY
        return FrameGrid(self.rate, midnight, 0)

    def now(self) -> Timecode:
        """The timecode at this instant (for the status datagram, on another thread than
        the frames': it uses the offset as last measured and never measures it)."""
        capture_ns = time.monotonic_ns()
        return self.timecode(capture_ns, capture_ns + self.offset.offset_ns)
