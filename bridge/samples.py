"""What parsers produce: one record per sensor reading, in the device's own frame.

Parsers are pure (bytes in, records out) and know nothing of the studio: they convert the
device's units to metres and its angle encoding to a quaternion, and leave the placement
of the transmitter in the studio to :mod:`bridge.placement`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ..common import plausibility
from ..common.rotation_floats import Quaternion, Vector, quat_normalise, quat_positive_w


class TrackerRecord(NamedTuple):
    """One 6-DOF reading of one sensor.

    ``station`` is the device's own sensor number (FASTRAK station 1..4, Flock bird
    address 1..14, Liberty sensor 1..16). ``position`` is in metres in the transmitter's
    frame (right-handed; for Polhemus and Ascension X forward, Y right, Z down), or None
    when the output list carries no position. ``orientation`` is (w, x, y, z) rotating
    sensor-frame vectors into the transmitter frame, or None when not reported.
    ``status`` is the device's error/warning byte as text: ``" "`` means OK.
    """

    station: int
    position: Vector | None
    orientation: Quaternion | None
    status: str = " "


class StrainRecord(NamedTuple):
    """One reading of a strain-gauge device: ``values`` are bend in [0, 1] per channel
    (0 = the device's minimum raw value, 1 = its maximum), in the device's channel order."""

    values: tuple[float, ...]
    status: str = " "


class CameraRecord(NamedTuple):
    """One camera-tracking reading (FreeD D1 meaning and units).

    Angles in degrees: pan from +Y, positive clockwise seen from above; tilt positive up;
    roll positive clockwise seen from behind. Position in metres, right-handed, Z up.
    ``zoom`` and ``focus`` are raw encoder counts; ``user`` is the 16-bit spare field.
    """

    camera_id: int
    pan: float
    tilt: float
    roll: float
    position: Vector
    zoom: int
    focus: int
    user: int = 0


@dataclass
class ParserStats:
    """Counts every parser keeps; all are totals since the parser was made."""

    records: int = 0
    errors: int = 0  # resynchronisations: each run of bytes that did not form a record
    bytes_skipped: int = 0
    bytes_seen: int = 0
    rejected: int = 0  # records that framed and checked but were physically implausible
    details: dict[str, int] = field(default_factory=dict)

    def count_error(self, reason: str, skipped: int = 0) -> None:
        self.errors += 1
        self.bytes_skipped += skipped
        self.details[reason] = self.details.get(reason, 0) + 1

    def count_rejected(self, reason: str) -> None:
        self.rejected += 1
        self.details[reason] = self.details.get(reason, 0) + 1


NEED_MORE = object()
"""What :meth:`ResyncingParser._read_record` answers when the record at the start is not
all there yet: the scan stops and waits for more bytes."""

NOT_A_RECORD = object()
"""What :meth:`ResyncingParser._read_record` answers when the bytes at the start do not
form a record: one byte is dropped and the hunt goes on."""


class ResyncingParser:
    """The scan loop every resynchronising stream parser shares, as pyserial's
    ``Packetizer`` owns framing: find a record start, read one record there, and skip
    whatever did not form a record. A run of skipped bytes counts as one error in
    ``stats.errors`` however long it is, and every skipped byte in ``stats.bytes_skipped``.

    A protocol supplies :attr:`record_start` (the bytes a record starts with; or
    overrides :meth:`_find_start`) and :meth:`_read_record` (validate and decode the
    record at a start, or say it needs more bytes or is not one). Subclasses set
    ``self.stats`` and ``self._buffer = bytearray()``. A new parser starts in sync (the
    class default), also when a reader hands its stats over to a fresh parser after a
    reconnect.
    """

    stats: ParserStats
    _buffer: bytearray
    _in_sync: bool = True
    record_start: bytes | int = b""
    tracker_limits: TrackerLimits | None = None  # a device's own limits (class attribute)
    record_rate_hz: float | None = None  # records per second of one sensor, when known
    strain_limits: StrainLimits | None = None
    camera_limits: CameraLimits | None = None
    _plausibility: Plausibility | None = None

    @property
    def pending_bytes(self) -> int:
        """Bytes held from the wire that do not form a whole record yet (bounded: a
        parser never holds more than its longest record plus one read)."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list:
        """Add bytes from the wire; return every record completed by them."""
        self.stats.bytes_seen += len(data)
        buffer = self._buffer
        buffer += data
        records: list = []
        start = 0
        end = len(buffer)
        while True:
            found = self._find_start(buffer, start, end)
            if found < 0:
                keep = self._kept_tail(buffer, start, end)
                self._skip(end - keep - start)
                start = end - keep
                break
            self._skip(found - start)
            start = found
            result = self._read_record(buffer, start, end)
            if result is NEED_MORE:
                break
            if result is NOT_A_RECORD:
                self._skip(1)
                start += 1
                continue
            record, length = result
            if record is not None:  # None: a record the parser filters out (another camera)
                records.append(record)
            self._in_sync = True
            start += length
        del buffer[:start]
        self.stats.records += len(records)
        return records

    def _find_start(self, buffer: bytearray, start: int, end: int) -> int:
        """Where the next record may start at or after ``start`` (-1: nowhere)."""
        return buffer.find(self.record_start, start, end)

    def _kept_tail(self, buffer: bytearray, start: int, end: int) -> int:
        """How many bytes at the end to keep when no record start was found: a tail that
        may be the first bytes of a multi-byte :attr:`record_start`."""
        marker = self.record_start
        if isinstance(marker, int) or len(marker) < 2:
            return 0
        for keep in range(min(len(marker) - 1, end - start), 0, -1):
            if buffer[end - keep : end] == marker[:keep]:
                return keep
        return 0

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """The record at ``buffer[start]``: ``(record, length)`` (the record admitted by
        :meth:`_admit`, or None when it is valid but filtered out), :data:`NEED_MORE`
        or :data:`NOT_A_RECORD`."""
        raise NotImplementedError

    def _admit(self, record, key=None):
        """``record`` made plausible (quaternions normalised), or None when it is not:
        the reason is counted in ``stats.rejected`` and ``stats.details``, and the caller
        treats the bytes as not a record (drop one, hunt on)."""
        checker = self._plausibility
        if checker is None:
            checker = self._plausibility = Plausibility(
                self.stats,
                self.tracker_limits,
                self.strain_limits,
                self.camera_limits,
                record_rate_hz=self.record_rate_hz,
            )
        checker.stats = self.stats  # a reader may hand its stats to a fresh parser
        return checker.check(record, key)

    def _skip(self, count: int) -> None:
        if count <= 0:
            return
        if self._in_sync:
            self.stats.errors += 1
            self._in_sync = False
        self.stats.bytes_skipped += count


# --------------------------------------------------------------------------------------
# Physical plausibility: a record that frames and passes its checksum can still be
# damaged (a one-bit flip in a float's exponent makes 1e19 m and keeps the framing
# intact). Every reading passes its device's limits before it becomes a sample.


@dataclass(frozen=True)
class TrackerLimits:
    """What a 6-DOF sensor can physically report, in the device's own frame.

    ``max_range_m``: the largest distance from the transmitter a reading may have;
    ``max_step_m`` and ``max_turn_deg``: the largest change between two consecutive
    records of one sensor (a real jump, after a drop-out or a reconnect, is accepted
    once a second record agrees with it); ``unit_tolerance``: the largest
    ``abs(|q|^2 - 1)`` of a quaternion as the device sends it (default: the shared
    :data:`~lucy_live.common.plausibility.UNIT_TOLERANCE`, which the wire decoder holds
    every frame to).
    """

    max_range_m: float = 5.0
    max_step_m: float = 0.5
    max_turn_deg: float = 90.0
    unit_tolerance: float = plausibility.UNIT_TOLERANCE
    max_turn_deg_per_s: float | None = None
    """With the sensor's record rate (``Plausibility(record_rate_hz=...)``): the largest
    turn per record is also at most this over the rate (degrees per second)."""

    def turn_per_record_deg(self, record_rate_hz: float | None) -> float:
        """The largest turn between two records of one sensor (degrees)."""
        if self.max_turn_deg_per_s is None or not record_rate_hz:
            return self.max_turn_deg
        return min(self.max_turn_deg, self.max_turn_deg_per_s / record_rate_hz)


@dataclass(frozen=True)
class StrainLimits:
    """Bend values in :data:`~lucy_live.common.plausibility.STRAIN_RANGE` ([0, 1]);
    ``max_step`` the largest change between two records."""

    max_step: float = 0.6


@dataclass(frozen=True)
class CameraLimits:
    """A camera head: ``max_angle_deg`` for pan and roll (tilt within
    :data:`~lucy_live.common.plausibility.CAMERA_MAX_TILT_DEG`), ``max_range_m`` from the
    tracking origin, largest change between two messages (defaults: the shared limits of
    :mod:`lucy_live.common.plausibility`, which the wire decoder holds every frame to)."""

    max_angle_deg: float = plausibility.CAMERA_MAX_ANGLE_DEG
    max_range_m: float = plausibility.CAMERA_RANGE_M
    max_step_deg: float = 45.0
    max_step_m: float = 1.0


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class Plausibility:
    """Checks readings of one device against its limits, keeping the last accepted
    reading of each sensor (for the rate of change). :meth:`check` returns the reading
    to use (quaternions normalised) or None, counting the reason in ``stats``.

    A reading that jumps further than the limits allow is refused; if the next one of
    the same sensor agrees with it (within the same limits) the sensor really moved
    (or was put down elsewhere while unplugged) and that next one is accepted.
    """

    def __init__(
        self,
        stats: ParserStats,
        tracker: TrackerLimits | None = None,
        strain: StrainLimits | None = None,
        camera: CameraLimits | None = None,
        *,
        record_rate_hz: float | None = None,
    ) -> None:
        self.stats = stats
        self.record_rate_hz = record_rate_hz  # of one sensor: the rate-aware turn limit
        self.tracker = tracker or TrackerLimits()
        self.strain = strain or StrainLimits()
        self.camera = camera or CameraLimits()
        self._last: dict = {}
        self._candidate: dict = {}

    def check(self, record, key=None):
        """``key`` names the sensor for the rate of change (default: its station)."""
        if isinstance(record, TrackerRecord):
            reason, record = self._tracker(record, key)
        elif isinstance(record, StrainRecord):
            reason = self._strain(record, key)
        elif isinstance(record, CameraRecord):
            reason = self._camera(record, key)
        else:  # pragma: no cover - a parser bug
            raise TypeError(f"no plausibility check for {type(record).__name__}")
        if reason is not None:
            self.stats.count_rejected(reason)
            return None
        return record

    def _continuity(self, key, value, jumped) -> str | None:
        last = self._last.get(key)
        if last is not None and jumped(last, value):
            candidate = self._candidate.get(key)
            self._candidate[key] = value
            if candidate is None or jumped(candidate, value):
                return "jump between consecutive records"
        self._last[key] = value
        self._candidate.pop(key, None)
        return None

    def _tracker(self, record: TrackerRecord, key) -> tuple[str | None, TrackerRecord]:
        limits = self.tracker
        position, orientation = record.position, record.orientation
        if position is not None:
            if not _finite(position):
                return "non-finite position", record
            if math.hypot(*position) > limits.max_range_m:
                return "position outside the working range", record
        if orientation is not None:
            if not _finite(orientation):
                return "non-finite orientation", record
            norm_squared = sum(c * c for c in orientation)
            if abs(norm_squared - 1.0) > limits.unit_tolerance:
                return "orientation not a unit quaternion", record
            orientation = quat_positive_w(quat_normalise(orientation))
            record = record._replace(orientation=orientation)
        turn_deg = limits.turn_per_record_deg(self.record_rate_hz)
        cos_half = math.cos(math.radians(turn_deg) / 2.0)

        def jumped(a, b) -> bool:
            (pa, qa), (pb, qb) = a, b
            if pa is not None and pb is not None and math.dist(pa, pb) > limits.max_step_m:
                return True
            if qa is not None and qb is not None:
                return abs(sum(x * y for x, y in zip(qa, qb, strict=True))) < cos_half
            return False

        key = ("tracker", record.station) if key is None else key
        reason = self._continuity(key, (position, orientation), jumped)
        return reason, record

    def _strain(self, record: StrainRecord, key) -> str | None:
        values = record.values
        if not _finite(values):
            return "non-finite strain"
        if any(plausibility.strain_problem(v) is not None for v in values):
            return "strain outside 0..1"
        step = self.strain.max_step

        def jumped(a, b) -> bool:
            return len(a) != len(b) or any(abs(x - y) > step for x, y in zip(a, b, strict=True))

        return self._continuity(("strain",) if key is None else key, values, jumped)

    def _camera(self, record: CameraRecord, key) -> str | None:
        limits = self.camera
        angles = (record.pan, record.tilt, record.roll)
        if not _finite(angles) or not _finite(record.position):
            return "non-finite camera value"
        if (
            abs(record.tilt) > plausibility.CAMERA_MAX_TILT_DEG
            or max(abs(record.pan), abs(record.roll)) > limits.max_angle_deg
        ):
            return "camera angle outside its range"
        if math.hypot(*record.position) > limits.max_range_m:
            return "camera position outside the working range"

        def jumped(a, b) -> bool:
            (aa, pa), (ab, pb) = a, b
            if math.dist(pa, pb) > limits.max_step_m:
                return True
            # Pan may wrap (359 -> -1 degrees is a small turn).
            return any(
                abs((x - y + 180.0) % 360.0 - 180.0) > limits.max_step_deg
                for x, y in zip(aa, ab, strict=True)
            )

        key = ("camera", record.camera_id) if key is None else key
        return self._continuity(key, (angles, record.position), jumped)
