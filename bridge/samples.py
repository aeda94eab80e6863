"""What parsers produce: one record per sensor reading, in the device's own frame.

Parsers are pure (bytes in, records out) and know nothing of the studio: they convert the
device's units to metres and its angle encoding to a quaternion, and leave the placement
of the transmitter in the studio to :mod:`bridge.placement`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from .rotations import Quaternion, Vector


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
    details: dict[str, int] = field(default_factory=dict)

    def count_error(self, reason: str, skipped: int = 0) -> None:
        self.errors += 1
        self.bytes_skipped += skipped
        self.details[reason] = self.details.get(reason, 0) + 1


class ResyncingParser:
    """What every resynchronising stream parser shares: a run of bytes that did not form
    a record is skipped and counted as one error, however long it is.

    Subclasses set ``self.stats`` and set ``self._in_sync = True`` when a record parses.
    A new parser starts in sync (the class default), also when a reader hands its stats
    over to a fresh parser after a reconnect.
    """

    stats: ParserStats
    _in_sync: bool = True

    def _skip(self, count: int) -> None:
        if count <= 0:
            return
        if self._in_sync:
            self.stats.errors += 1
            self._in_sync = False
        self.stats.bytes_skipped += count
