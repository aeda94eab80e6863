"""Ticks locked to the studio's frame clock: which studio frame a tick belongs to, what it
missed or repeated, and how far from the aimed-for moment inside the frame it ran.

A broadcast studio runs on a video frame rate and house timecode. A tick locked to the
studio's :class:`~lucy_live.common.timecode.FrameGrid` belongs to frame N (the frame the
studio clock is in when it runs) and shows the body at the start of N minus the body delay,
the camera and the lens at their own delays; every machine told the same grid picks the
same instants for the same N. Blender's timer is asked to run each tick
:attr:`FrameLock.target_phase` of a frame after the frame starts, so that a timer firing a
little early or late still lands in the frame it was meant for.

Counts, against the frame clock: ``shown`` (ticks that showed a new frame), ``repeated``
(ticks that ran again inside a frame already shown: nothing new to show), ``skipped``
(frames no tick ran in). Phase: the tick's moment inside its frame minus the target, in
frames. Pure Python: no numpy, no Blender.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Final

from ...common.timecode import FrameGrid, Rate, Timecode

DEFAULT_TARGET_PHASE: Final = 0.25  # of a frame after its start: early or late by < 1/4 is fine
PHASE_WINDOW: Final = 4096  # newest ticks' phases kept for the median and p99
MAX_CATCH_UP: Final = 8  # missed frames solved (not shown) to keep the filters' history
# A render node (a render takes several frames) solves every frame it did not render, up
# to this many (10 s at 60 fps), so its filters hold what every other node's hold.
RENDER_NODE_CATCH_UP: Final = 600
MAX_REPLAY: Final = 64  # frames from the stream's start solved when a lock (re)starts
ESTIMATE_SPAN_NS: Final = 1_000_000_000  # a grid estimated from frames: refined for 1 s


@dataclass(frozen=True)
class TickPlan:
    """What one locked tick does: show ``frame`` (a frame count on the grid), after
    solving the ``missed`` frames' poses without showing them (so the solver's filters
    see every frame, as on a machine that missed none; at most the newest
    :data:`MAX_CATCH_UP`); ``repeat``: the frame was already shown (show nothing new);
    ``restart``: the first frame, the studio's grid changed, or the frame clock went back:
    the solver starts afresh (and the caller replays the stream from its first frame, up to
    :data:`MAX_REPLAY` frames, so machines that locked at different ticks agree)."""

    frame: int
    missed: tuple[int, ...] = ()
    repeat: bool = False
    restart: bool = False


@dataclass(frozen=True)
class FrameLockStats:
    """The lock's counts for the panel and the summary. ``phase_*_frames``: median and
    99th percentile of |phase - target| over the newest ticks, in frames (None before a
    tick); ``frame`` and ``timecode``: the frame last shown."""

    rate: str
    frame: int | None
    timecode: str
    shown: int
    repeated: int
    skipped: int
    restarts: int
    phase_median_frames: float | None
    phase_p99_frames: float | None


class FrameLock:
    """Counts ticks against a :class:`FrameGrid` and plans each one (see the module
    docstring). ``target_phase``: where inside a frame (0 its start, 1 the next frame's)
    ticks are aimed. ``max_catch_up``: the most missed frames a plan asks to solve (the
    newest of them): an operator's session keeps its next tick on time
    (:data:`MAX_CATCH_UP`); a render node keeps its filters equal to every other node's
    (:data:`RENDER_NODE_CATCH_UP`)."""

    def __init__(
        self, target_phase: float = DEFAULT_TARGET_PHASE, max_catch_up: int = MAX_CATCH_UP
    ) -> None:
        if not 0.0 <= target_phase < 1.0:
            raise ValueError(f"target_phase {target_phase}: expected 0 <= phase < 1 frame")
        if max_catch_up < 0:
            raise ValueError(f"max_catch_up {max_catch_up}: expected 0 or more frames")
        self.target_phase = target_phase
        self.max_catch_up = max_catch_up
        self.last_frame: int | None = None
        self.rate: Rate | None = None
        self.grid: FrameGrid | None = None
        self.shown = 0
        self.repeated = 0
        self.skipped = 0
        self.restarts = 0
        self.held_in_a_row = 0  # consecutive frames held back (their body frame was late)
        self._undo: tuple[int | None, int] | None = None  # the last plan's (last, skipped)
        self._phases: collections.deque[float] = collections.deque(maxlen=PHASE_WINDOW)

    def plan(self, grid: FrameGrid, studio_now_ns: int) -> TickPlan:
        """The plan of a tick running at studio instant ``studio_now_ns`` (ns since the
        Unix epoch), counted."""
        frame = grid.frame_at(studio_now_ns)
        phase = (studio_now_ns - grid.start_ns(frame)) / grid.frame_ns
        self._phases.append(abs(phase - self.target_phase))
        last = self.last_frame
        if grid != self.grid:  # the first tick, or the studio's clock changed (its rate,
            # or the announced grid replacing the one estimated from frames)
            self.restarts += last is not None
            last = None
            self.rate, self.grid = grid.rate, grid
        if last is not None and frame == last:
            self.repeated += 1
            self._undo = None
            return TickPlan(frame, repeat=True)
        self._undo = (self.last_frame, self.skipped)
        self.shown += 1
        self.last_frame = frame
        if last is None:
            return TickPlan(frame, restart=True)
        gap = frame - last - 1
        if gap < 0:  # the clock stepped back, or the studio's grid moved
            self.restarts += 1
            return TickPlan(frame, restart=True)
        self.skipped += gap
        # Past max_catch_up the newest missed frames only: solving a long stall's every
        # frame would make the next tick later still.
        first = max(last + 1, frame - self.max_catch_up)
        return TickPlan(frame, missed=tuple(range(first, frame)))

    def hold(self, late: bool = True) -> None:
        """The frame just planned cannot be shown yet (``late``: its body frame has not
        arrived; else the stream has stopped): undo its counting, so the next tick solves
        it as a missed frame (its data there by then) and counts it skipped once. The
        caller shows nothing new meanwhile."""
        if self._undo is None:
            raise ValueError("hold() follows a plan that showed a new frame")
        self.last_frame, self.skipped = self._undo
        self._undo = None
        self.shown -= 1
        self.held_in_a_row += 1 if late else 0

    def shown_on_time(self) -> None:
        """The frame just planned was shown with its own body frame."""
        self.held_in_a_row = 0

    def seconds_to_next(self, grid: FrameGrid, studio_now_ns: int) -> float:
        """Seconds from ``studio_now_ns`` to the next frame's target moment (what the
        Blender timer is asked to wait)."""
        frame = grid.frame_at(studio_now_ns)
        # Integers first: a float of ns since 1970 is only good to 256 ns.
        to_next_start = grid.start_ns(frame + 1) - studio_now_ns
        return max(0.0, (to_next_start + self.target_phase * grid.frame_ns) / 1e9)

    def stats(self) -> FrameLockStats:
        phases = sorted(self._phases)
        rate, last = self.rate, self.last_frame
        label = "" if rate is None or last is None else str(Timecode(last, rate))
        return FrameLockStats(
            rate="" if rate is None else rate.spelling,
            frame=last,
            timecode=label,
            shown=self.shown,
            repeated=self.repeated,
            skipped=self.skipped,
            restarts=self.restarts,
            phase_median_frames=_quantile(phases, 0.5),
            phase_p99_frames=_quantile(phases, 0.99),
        )


def _quantile(sorted_values: list[float], q: float) -> float | None:
    """The ``q`` quantile of ``sorted_values`` (nearest rank), None when empty."""
    if not sorted_values:
        return None
    index = min(len(sorted_values) - 1, max(0, round(q * (len(sorted_values) - 1))))
    return sorted_values[index]


class GridEstimate:
    """The frame clock as far as the frames tell it, for a bridge whose status (and so its
    announced grid) does not arrive: a frame stamped with timecode T at studio time s
    proves T started at or before s, so the latest start consistent with every frame seen
    is the estimate (within one capture period of the truth: 10 ms at 100 frames/s).
    Machines estimating alike may differ by that much; lock to the announced grid for
    bit-identical poses across machines. The estimate is refined over the first
    :data:`ESTIMATE_SPAN_NS` of studio time, then kept (each change restarts the lock)."""

    def __init__(self) -> None:
        self.grid: FrameGrid | None = None
        self._first_ns: int | None = None

    def observe(self, studio_ns: int | None, timecode: Timecode | None) -> FrameGrid | None:
        if studio_ns is None or timecode is None:
            return self.grid
        grid = self.grid
        if grid is None or grid.rate is not timecode.rate or timecode.frame < grid.anchor_frame:
            self.grid = FrameGrid(timecode.rate, studio_ns, timecode.frame)
            self._first_ns = studio_ns
            return self.grid
        if studio_ns - self._first_ns > ESTIMATE_SPAN_NS:
            return grid
        anchor = studio_ns - timecode.rate.frame_start_ns(timecode.frame - grid.anchor_frame)
        if anchor < grid.anchor_ns:
            self.grid = FrameGrid(grid.rate, anchor, grid.anchor_frame)
        return self.grid
