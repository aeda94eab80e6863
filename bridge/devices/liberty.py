"""Polhemus Liberty / Patriot / Latus binary records.

Header, 8 bytes little-endian: preamble ``'LY'`` (Liberty), ``'PA'`` (Patriot) or
``'LU'`` (Latus); station as a binary number 1..16; the command that started the
output (``'C'`` continuous, ``'P'`` single); error byte (space = none); a reserved byte;
payload length as int16. The payload holds the output-list items as little-endian
float32 (2 position x y z in inches, 7 quaternion w x y z) or uint32 (8 timestamp in
milliseconds); 0 is one space byte. Resync: hunt for the preamble, check the station and
the payload length against the station's output list.

Setup commands (``F1`` binary, ``C`` continuous, ``P`` single) end with CR; the
output-list command ``O*,2,7,8\\r`` (all stations) follows FASTRAK's form and is
*unconfirmed* for Liberty.
"""

from __future__ import annotations

import struct

from ..samples import (
    NEED_MORE,
    NOT_A_RECORD,
    ParserStats,
    ResyncingParser,
    TrackerLimits,
    TrackerRecord,
)

INCH_M = 0.0254
PREAMBLES = {"liberty": b"LY", "patriot": b"PA", "latus": b"LU"}
CYCLE_RATE_HZ = {"liberty": 240.0, "patriot": 60.0, "latus": 188.0}
"""Cycles a second each model sends (every cycle carries every sensor; Latus *unconfirmed*)."""
HEADER = struct.Struct("<2sBBBBh")
MAX_STATIONS = 16
ITEM_BYTES = {0: 1, 2: 12, 7: 16, 8: 4}
DEFAULT_ITEMS = (2, 7)


class LibertyError(ValueError):
    """A Liberty setting that cannot be used."""


def check_items(items: tuple[int, ...]) -> tuple[int, ...]:
    for item in items:
        if item not in ITEM_BYTES:
            known = ",".join(str(i) for i in sorted(ITEM_BYTES))
            raise LibertyError(f"output list item {item} is unknown; expected one of {known}")
    if not items:
        raise LibertyError("output list is empty; expected items such as 2,7")
    return items


def payload_length(items: tuple[int, ...]) -> int:
    return sum(ITEM_BYTES[i] for i in items)


def encode_record(
    station: int,
    items: tuple[int, ...] = DEFAULT_ITEMS,
    *,
    position_in: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quaternion: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    timestamp_ms: int = 0,
    command: bytes = b"C",
    preamble: bytes = b"LY",
    error: bytes = b" ",
) -> bytes:
    """One binary record; position in inches, quaternion (w, x, y, z)."""
    if not 1 <= station <= MAX_STATIONS:
        raise LibertyError(f"station {station} is out of range; expected 1..{MAX_STATIONS}")
    parts = []
    for item in check_items(items):
        if item == 0:
            parts.append(b" ")
        elif item == 2:
            parts.append(struct.pack("<3f", *position_in))
        elif item == 7:
            parts.append(struct.pack("<4f", *quaternion))
        elif item == 8:
            parts.append(struct.pack("<I", timestamp_ms & 0xFFFFFFFF))
    payload = b"".join(parts)
    header = HEADER.pack(preamble, station, command[0], error[0], 0, len(payload))
    return header + payload


LIMITS = TrackerLimits(max_range_m=5.0, max_step_m=0.5, max_turn_deg=90.0, unit_tolerance=0.01)
"""Liberty's plausible readings: the transmitter's working range (a few metres), at most
0.5 m and 90 degrees between two records of one sensor (240 records/s), unit quaternions."""


class LibertyParser(ResyncingParser):
    """Incremental parser of Liberty binary records (same output list on every station).

    ``stations``: the sensors plugged in (default all 16); a record from any other is
    damaged. A record that frames but is not physically plausible (:data:`LIMITS`) is refused,
    counted in ``stats.rejected``, and its bytes hunted through like any other damage.
    """

    tracker_limits = LIMITS

    def __init__(
        self, items: tuple[int, ...] = DEFAULT_ITEMS, *, model: str = "liberty", stations=None
    ) -> None:
        if model not in PREAMBLES:
            raise LibertyError(
                f"model {model!r} is unknown; expected one of {', '.join(PREAMBLES)}"
            )
        self.items = check_items(tuple(items))
        self.preamble = PREAMBLES[model]
        self.record_start = self.preamble
        self.payload_length = payload_length(self.items)
        # The sensors plugged in: a record naming another is a damaged station byte.
        self.stations = frozenset(stations or range(1, MAX_STATIONS + 1))
        self.stats = ParserStats()
        self._buffer = bytearray()
        self.last_timestamp_ms: int | None = None

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """A header naming a plugged-in station and this output list's payload length,
        then a payload that decodes to a plausible record."""
        if end - start < HEADER.size:
            return NEED_MORE
        _, station, _command, error, _reserved, length = HEADER.unpack_from(buffer, start)
        if station not in self.stations or length != self.payload_length:
            return NOT_A_RECORD
        total = HEADER.size + self.payload_length
        if end - start < total:
            return NEED_MORE
        record = self._decode(buffer, start + HEADER.size, station, error)
        if record is not None:
            record = self._admit(record)
        if record is None:
            return NOT_A_RECORD
        return record, total

    def _decode(self, buffer, offset: int, station: int, error: int) -> TrackerRecord | None:
        position = None
        orientation = None
        for item in self.items:
            if item == 2:
                x, y, z = struct.unpack_from("<3f", buffer, offset)
                position = (x * INCH_M, y * INCH_M, z * INCH_M)
            elif item == 7:
                orientation = struct.unpack_from("<4f", buffer, offset)
            elif item == 8:
                (self.last_timestamp_ms,) = struct.unpack_from("<I", buffer, offset)
            offset += ITEM_BYTES[item]
        status = chr(error) if 32 <= error < 127 else "?"
        return TrackerRecord(station, position, orientation, status)


def init_commands(items: tuple[int, ...] = DEFAULT_ITEMS) -> list[bytes]:
    """Stop, binary output, output list for every station, continuous."""
    listed = ",".join(str(i) for i in check_items(items))
    return [b"P\r", b"F1\r", b"U0\r", f"O*,{listed}\r".encode("ascii"), b"C\r"]
