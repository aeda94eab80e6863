"""Link statistics: totals, counts over the last second, latency percentiles and per-point
health, as one immutable snapshot (:class:`LinkStats`) the UI can read at any time.

Clocks: every ``*_ns`` time here is ``time.monotonic_ns()`` of this machine (arrival) or of
the bridge's machine (capture, sent). On one machine they are the same clock (Linux
CLOCK_MONOTONIC, macOS mach_absolute_time, Windows QueryPerformanceCounter are each
system-wide), so send -> arrival is a true transit time; with the bridge on another
machine the two clocks have unrelated origins and the transit figures only show jitter.
"""

from __future__ import annotations

import collections
import enum
from dataclasses import dataclass
from typing import Final

import numpy as np

from ...common import wire
from ...common.body import POINT_COUNT

WINDOW_NS: Final = 1_000_000_000  # "the last second"
BUCKETS: Final = 100  # 10 ms steps: the last-second counts move in 10 ms steps
LATENCY_SAMPLES: Final = 4096  # newest frames kept for the percentiles (bounded under a flood)
DEFAULT_STALE_AFTER_S: Final = 0.25  # the bridge's own default stale timeout
DEFAULT_LOST_AFTER_S: Final = 1.0

POINT_OK: Final = "ok"
POINT_STALE: Final = "stale"
POINT_LOST: Final = "lost"


class Count(enum.IntEnum):
    """The per-second counters kept by :class:`SlidingCounts`."""

    RECEIVED = 0  # datagrams that decoded: in-order, late, repeated and too-old ones
    IN_ORDER = 1
    LATE = 2
    REPEATED = 3
    TOO_OLD = 4
    LOST = 5  # sequence numbers skipped by frames that arrived in the window
    MALFORMED = 6
    APPLIED = 7  # frames the caller applied (LiveReceiver.note_applied)


class SlidingCounts:
    """Event counts over the last second, in :data:`BUCKETS` buckets of local monotonic
    time (bounded memory whatever the rate). Not thread-safe: the receiver locks it."""

    def __init__(self, kinds: int = len(Count)) -> None:
        self._bucket_ns = WINDOW_NS // BUCKETS
        self._kinds = kinds
        self._stamps = [-1] * BUCKETS
        self._counts = [[0] * kinds for _ in range(BUCKETS)]

    def add(self, kind: int, now_ns: int, amount: int = 1) -> None:
        bucket = now_ns // self._bucket_ns
        slot = bucket % BUCKETS
        if self._stamps[slot] != bucket:
            self._stamps[slot] = bucket
            self._counts[slot] = [0] * self._kinds
        self._counts[slot][kind] += amount

    def last_second(self, now_ns: int) -> list[int]:
        """Per kind, the events of the last second (the current bucket and the 99 before)."""
        oldest = now_ns // self._bucket_ns - BUCKETS + 1
        totals = [0] * self._kinds
        for stamp, counts in zip(self._stamps, self._counts, strict=True):
            if stamp >= oldest:
                for kind, value in enumerate(counts):
                    totals[kind] += value
        return totals


class LatencyWindow:
    """(arrival, send -> arrival, capture -> send, studio arrival - studio capture) of the
    newest frames, all ns (the last None when the frame or the arrival has no studio
    time). The receiver copies it under its lock (:meth:`copy`) and computes from the
    copy outside, so a panel redraw never holds up the receiving thread."""

    def __init__(self, size: int = LATENCY_SAMPLES) -> None:
        self._samples: collections.deque[tuple] = collections.deque(maxlen=size)

    def add(self, arrival_ns: int, frame: wire.Frame, arrival_studio_ns: int | None = None) -> None:
        studio = frame.studio_time_ns
        self._samples.append(
            (
                arrival_ns,
                arrival_ns - frame.sent_time_ns,
                frame.sent_time_ns - frame.capture_time_ns,
                None if studio is None or arrival_studio_ns is None else arrival_studio_ns - studio,
            )
        )

    def copy(self) -> list[tuple]:
        return list(self._samples)


def studio_clock_offset_ms(samples: list[tuple], now_ns: int) -> float | None:
    """This machine's realtime clock minus the bridge's studio clock (ms), from the frame
    of the last second that travelled fastest (its transit, well under a millisecond on a
    studio network, is included): about 0 when both machines keep their clocks on PTP or
    NTP, seconds when one does not. None without v2 frames in the last second."""
    cutoff = now_ns - WINDOW_NS
    values = [sample[3] for sample in samples if sample[0] >= cutoff and sample[3] is not None]
    return min(values) / 1e6 if values else None


def recent_latencies(samples: list[tuple[int, int, int]], now_ns: int) -> np.ndarray:
    """(K, 2) transit and build times (ns) of the frames that arrived in the last second."""
    cutoff = now_ns - WINDOW_NS
    rows = [(t, b) for arrival, t, b, _studio in samples if arrival >= cutoff]
    return np.array(rows, dtype=np.int64).reshape(-1, 2)


def arrival_minus_capture_ns(samples: list[tuple[int, int, int]], now_ns: int) -> int | None:
    """The smallest (arrival - capture) of the last second: this machine's clock minus the
    bridge's capture clock, for the frame that travelled fastest (None: no frame)."""
    cutoff = now_ns - WINDOW_NS
    values = [t + b for arrival, t, b, _studio in samples if arrival >= cutoff]
    return min(values) if values else None


def percentile_ms(values_ns: np.ndarray, q: float) -> float | None:
    """The ``q``-th percentile of ``values_ns`` in milliseconds (None when empty)."""
    if not len(values_ns):
        return None
    return float(np.percentile(values_ns, q)) / 1e6


def point_health(
    wire_status: int,
    last_ok_ns: int | None,
    last_frame_ns: int | None,
    now_ns: int,
    stale_after_s: float,
    lost_after_s: float,
) -> str:
    """ok / stale / lost for one body point (or the strain block, or the camera).

    From the newest frame's wire status, when that frame arrived (``last_frame_ns``) and
    when a frame last carried the point ok or warning (``last_ok_ns``; None: never), all
    local monotonic ns. Lost: no frame for ``lost_after_s`` (the link is down), the wire
    says lost, the point not ok for ``lost_after_s``, or never ok and not carried. Stale:
    no frame for ``stale_after_s``, the wire says stale (the bridge repeats a last value),
    or the point not ok for ``stale_after_s``. A warning counts as ok (usable values).
    """
    if last_frame_ns is None or wire_status == wire.STATUS_LOST:
        return POINT_LOST
    since_frame_s = (now_ns - last_frame_ns) / 1e9
    since_ok_s = None if last_ok_ns is None else (now_ns - last_ok_ns) / 1e9
    if since_frame_s > lost_after_s or (since_ok_s is not None and since_ok_s > lost_after_s):
        return POINT_LOST
    if wire_status == wire.STATUS_STALE or since_frame_s > stale_after_s:
        return POINT_STALE
    if since_ok_s is None:
        return POINT_LOST
    if since_ok_s > stale_after_s:
        return POINT_STALE
    return POINT_OK


@dataclass(frozen=True)
class LinkStats:
    """One snapshot of the link (:meth:`LiveReceiver.stats`), safe to keep and read.

    Totals since :meth:`LiveReceiver.start` (every datagram counts in exactly one of
    ``malformed``, ``in_order``, ``late``, ``repeated``, ``too_old``; ``received`` is the
    sum of the last four, the datagrams that decoded):

    - ``in_order``: newer than every frame before (used, and recorded);
    - ``late``: arrived after a newer frame and filled a gap (used, and recorded);
    - ``repeated``: a sequence number already received (dropped);
    - ``too_old``: behind by more than the sequence window, or older than the first frame
      (dropped: cannot tell whether it fills a gap);
    - ``lost``: sequence numbers skipped and not (yet) filled by a late frame;
    - ``malformed``: datagrams that are not wire frames this add-on reads (v2 or v1; any
      decode failure);
    - ``restarts``: times the bridge started a new stream (its numbers began again).

    ``*_last_s`` fields count the same events over the last second of local time (10 ms
    steps); ``lost_last_s`` counts numbers skipped by frames that arrived in it.
    ``frames_per_s`` is ``received_last_s``; ``applied_per_s`` counts
    :meth:`LiveReceiver.note_applied` calls in the last second.

    Latency over the frames of the last second, milliseconds, None without frames:
    ``transit_*_ms`` send -> arrival (valid when the bridge runs on this machine, see the
    module docstring), ``build_*_ms`` capture -> send (the bridge's own delay, its clock
    only). ``newest_age_s``: seconds since the newest frame arrived (local clock);
    ``newest_capture_age_s``: local now minus its capture time (same-machine assumption).

    ``point_status``: per :data:`lucy_live.common.body.BODY_POINTS`, ``"ok"``, ``"stale"`` or
    ``"lost"`` (:func:`point_health`); ``point_ok_age_s`` seconds since each was last ok
    (None: never). ``strain_status`` and ``camera_status`` likewise.
    ``receive_buffer_bytes`` is the SO_RCVBUF the operating system granted (Linux reports
    double the bytes it accounts, and caps requests at net.core.rmem_max).
    ``ring_frames`` and ``ring_span_s`` (capture seconds, oldest to newest) describe the
    ring; ``recording_path`` (None when not recording), ``recorded_frames`` and
    ``recording_errors`` the take being written; ``internal_errors`` counts socket errors
    and bugs caught on the thread, the newest described in ``last_error``.

    ``performer_frames``: (performer id, frames received with it), by id, since the start
    (several performers share one stream; the point health above is one performer's).
    ``studio_clock_offset_ms``: this machine's realtime clock minus the bridge's studio
    clock (see :func:`studio_clock_offset_ms`); None without v2 frames in the last second.
    """

    time_ns: int
    address: str
    port: int
    running: bool
    receive_buffer_bytes: int
    received: int
    in_order: int
    late: int
    repeated: int
    too_old: int
    lost: int
    malformed: int
    restarts: int
    received_last_s: int
    in_order_last_s: int
    late_last_s: int
    repeated_last_s: int
    too_old_last_s: int
    lost_last_s: int
    malformed_last_s: int
    frames_per_s: float
    applied: int
    applied_per_s: float
    transit_median_ms: float | None
    transit_p95_ms: float | None
    build_median_ms: float | None
    build_p95_ms: float | None
    newest_sequence: int | None
    newest_age_s: float | None
    newest_capture_age_s: float | None
    point_status: tuple[str, ...]
    point_ok_age_s: tuple[float | None, ...]
    strain_status: str
    camera_status: str
    ring_frames: int
    ring_span_s: float
    recording_path: str | None
    recorded_frames: int
    recording_errors: int
    internal_errors: int
    last_error: str
    performer_frames: tuple[tuple[int, int], ...] = ()
    studio_clock_offset_ms: float | None = None


class Health:
    """When each body point, the strain block and the camera were last ok (local ns),
    and their status in the newest frame. Not thread-safe: the receiver locks it."""

    def __init__(self) -> None:
        self.point_last_ok_ns = np.full(POINT_COUNT, -1, dtype=np.int64)
        self.point_status = np.full(POINT_COUNT, wire.STATUS_ABSENT, dtype=np.uint8)
        self.strain_last_ok_ns: int | None = None
        self.strain_status = wire.STATUS_ABSENT
        self.camera_last_ok_ns: int | None = None
        self.camera_status = wire.STATUS_ABSENT
        self.last_frame_ns: int | None = None

    def update(self, frame: wire.Frame, arrival_ns: int) -> None:
        """Take the newest frame's statuses (call for in-order frames only)."""
        self.last_frame_ns = arrival_ns
        self.point_status = frame.status.copy()
        self.point_last_ok_ns[frame.status <= wire.STATUS_WARNING] = arrival_ns
        self.strain_status = frame.strain_status
        if frame.strain_status <= wire.STATUS_WARNING:
            self.strain_last_ok_ns = arrival_ns
        camera = frame.camera
        self.camera_status = wire.STATUS_ABSENT if camera is None else camera.status
        if camera is not None and camera.status <= wire.STATUS_WARNING:
            self.camera_last_ok_ns = arrival_ns

    def summary(self, now_ns: int, stale_after_s: float, lost_after_s: float):
        """(point statuses, point seconds since ok, strain status, camera status)."""
        thresholds = (stale_after_s, lost_after_s)
        statuses = []
        ages: list[float | None] = []
        for index in range(POINT_COUNT):
            last = int(self.point_last_ok_ns[index])
            last_ok = None if last < 0 else last
            statuses.append(
                point_health(
                    int(self.point_status[index]),
                    last_ok,
                    self.last_frame_ns,
                    now_ns,
                    stale_after_s,
                    lost_after_s,
                )
            )
            ages.append(None if last_ok is None else (now_ns - last_ok) / 1e9)
        last_frame = self.last_frame_ns
        strain = point_health(
            self.strain_status, self.strain_last_ok_ns, last_frame, now_ns, *thresholds
        )
        camera = point_health(
            self.camera_status, self.camera_last_ok_ns, last_frame, now_ns, *thresholds
        )
        return tuple(statuses), tuple(ages), strain, camera
