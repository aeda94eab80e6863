"""Polhemus FASTRAK: output lists, ASCII and binary records, commands.

Facts from ``docs``/PROTOCOLS.md: a record is ``'0'``, the station digit ``'1'..'4'``, an
error byte (space = OK, a letter = a warning), then the items of that station's output
list. ASCII numbers are 7 characters (``Sxxx.xx`` positions and angles, ``Sx.xxxx``
quaternions); binary numbers are little-endian IEEE-754 float32. Positions are inches by
default or centimetres after ``u``; angles are degrees (azimuth, elevation, roll);
quaternions are q0 q1 q2 q3 = (w, x, y, z). The transmitter frame is X forward, Y right,
Z down.

Item sizes the sources did not confirm (stylus switch, extended precision ASCII width) are
in :data:`ITEM_LAYOUTS`; override them through :class:`OutputList` if a unit disagrees.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from ...common.rotation_floats import (
    Quaternion,
    quat_from_euler_deg,
    quat_normalise,
    quat_positive_w,
)
from ..samples import (
    NEED_MORE,
    NOT_A_RECORD,
    ParserStats,
    ResyncingParser,
    TrackerLimits,
    TrackerRecord,
)

INCH_M = 0.0254
MAX_ELEVATION_DEG = 90.01  # elevation is +-90 degrees by definition (2 decimals in ASCII)
UNIT_TOLERANCE = 0.01  # |q|^2 - 1 of a quaternion as sent (4 decimals in ASCII)
CM_M = 0.01
RECORD_TYPE = ord("0")
MAX_STATIONS = 4
DEFAULT_OUTPUT_LIST = (2, 4, 1)
RECORDS_PER_S = 120.0
"""The unit's update rate, shared by its active stations (1: 120 Hz, 4: 30 Hz each)."""
LIMITS = TrackerLimits(
    max_range_m=4.6,
    max_step_m=0.5,
    max_turn_deg=90.0,
    unit_tolerance=UNIT_TOLERANCE,
    max_turn_deg_per_s=1000.0,
)
"""FASTRAK's plausible readings: within 15 ft (4.6 m, the Long Ranger's reach) of the
transmitter, at most 0.5 m and 90 degrees between two records of one station, and at
most 1000 degrees a second at the station's record rate (8.3 degrees a record with one
station, 33 with four; the fastest simulated motion turns 410 degrees a second)."""
EULER_AGREEMENT_DEG = 1.0
"""How far apart the Euler angles and the quaternion of one record may be, when both are
listed (the same reading twice; ASCII prints them to 0.01 degree and 0.0001)."""


@dataclass(frozen=True)
class ItemLayout:
    """How one output-list item is written: ``count`` numbers (0 for fixed bytes)."""

    name: str
    count: int  # numbers in the item (0: a fixed byte string)
    ascii_width: int  # characters per number in ASCII
    ascii_decimals: int
    fixed: bytes = b""  # for items that are literal bytes (space, CR LF)


# Item number -> layout. 16 (stylus) and the extended-precision ASCII widths are
# *unconfirmed*: 16 is taken as one number written "  0"/"  1"-style in 2 characters
# and as one float in binary; extended precision as 13-character "Sx.xxxxxxESxx" numbers.
ITEM_LAYOUTS: dict[int, ItemLayout] = {
    0: ItemLayout("space", 0, 0, 0, b" "),
    1: ItemLayout("crlf", 0, 0, 0, b"\r\n"),
    2: ItemLayout("position", 3, 7, 2),
    4: ItemLayout("euler", 3, 7, 2),
    11: ItemLayout("quaternion", 4, 7, 4),
    16: ItemLayout("stylus", 1, 2, 0),
    52: ItemLayout("position", 3, 13, -1),
    54: ItemLayout("euler", 3, 13, -1),
    61: ItemLayout("quaternion", 4, 13, -1),
}


class FastrakError(ValueError):
    """A FASTRAK setting that cannot be used (names the setting and the expected form)."""


@dataclass(frozen=True)
class OutputList:
    """One station's output list, e.g. ``(2, 11, 1)``, and the record layout it implies."""

    items: tuple[int, ...] = DEFAULT_OUTPUT_LIST

    def __post_init__(self) -> None:
        if not self.items:
            raise FastrakError("output list is empty; expected items such as 2,4,1")
        for item in self.items:
            if item not in ITEM_LAYOUTS:
                known = ",".join(str(i) for i in sorted(ITEM_LAYOUTS))
                raise FastrakError(f"output list item {item} is unknown; expected one of {known}")

    @classmethod
    def parse(cls, text: str) -> OutputList:
        """Parse ``"2,11,1"`` (the form the ``O`` command takes)."""
        try:
            items = tuple(int(part) for part in text.split(",") if part.strip())
        except ValueError:
            raise FastrakError(
                f"output list {text!r} is not a comma-separated list of item numbers such as 2,4,1"
            ) from None
        return cls(items)

    def record_length(self, binary: bool) -> int:
        """Bytes in one record of this list, the 3 header bytes included."""
        length = 3
        for item in self.items:
            layout = ITEM_LAYOUTS[item]
            if layout.count == 0:
                length += len(layout.fixed)
            else:
                length += layout.count * (4 if binary else layout.ascii_width)
        return length

    @property
    def terminator(self) -> int | None:
        """The byte every record must end with, when the list ends with a fixed item."""
        layout = ITEM_LAYOUTS[self.items[-1]]
        return layout.fixed[-1] if layout.count == 0 else None


def _format_ascii_number(value: float, layout: ItemLayout) -> bytes:
    width = layout.ascii_width
    if layout.ascii_decimals >= 0:
        # Right-justified with the sign against the digits, as in the example record
        # "   12.50  -3.25"; the device saturates rather than widening the field.
        limit = 10.0 ** (width - layout.ascii_decimals - 2) - 10.0**-layout.ascii_decimals
        clamped = max(-limit, min(limit, value))
        text = f"{clamped:{width}.{layout.ascii_decimals}f}"
        if text.strip() in ("-0.00", "-0.0000"):
            text = text.replace("-", " ")
        return text.encode("ascii")
    mantissa, exponent = f"{abs(value):.6e}".split("e")
    sign = "-" if value < 0 else " "
    return f"{sign}{mantissa}E{int(exponent):+03d}".encode("ascii")[:width].ljust(width)


def encode_record(
    station: int,
    output_list: OutputList,
    *,
    binary: bool,
    position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quaternion: Quaternion = (1.0, 0.0, 0.0, 0.0),
    stylus: int = 0,
    status: str = " ",
) -> bytes:
    """One record as the device writes it. ``position`` in the device's current units
    (inches or centimetres), angles in degrees, quaternion (w, x, y, z)."""
    if not 1 <= station <= 9:
        raise FastrakError(f"station {station} is out of range; expected 1..4")
    parts = [b"0", str(station).encode("ascii"), status.encode("ascii")[:1] or b" "]
    values_by_name = {
        "position": position,
        "euler": euler_deg,
        "quaternion": quaternion,
        "stylus": (float(stylus),),
    }
    for item in output_list.items:
        layout = ITEM_LAYOUTS[item]
        if layout.count == 0:
            parts.append(layout.fixed)
            continue
        values = values_by_name[layout.name]
        if binary:
            parts.append(struct.pack(f"<{layout.count}f", *values))
        else:
            parts.extend(_format_ascii_number(v, layout) for v in values)
    return b"".join(parts)


class FastrakParser(ResyncingParser):
    """Incremental parser for a FASTRAK byte stream (any mix of active stations).

    ``output_lists`` maps station number to its :class:`OutputList`; stations not in it
    are treated as corrupt bytes. ``units`` is ``"in"`` or ``"cm"``. Records come out in
    metres, transmitter frame, quaternion (w, x, y, z); Euler-only lists are converted.
    Bad bytes are skipped one at a time until a record checks out (see
    :meth:`feed`); every run of skipped bytes counts as one error in :attr:`stats`.
    """

    tracker_limits = LIMITS
    record_start = b"0"

    def __init__(
        self,
        output_lists: dict[int, OutputList] | None = None,
        *,
        binary: bool = True,
        units: str = "in",
    ) -> None:
        if units not in ("in", "cm"):
            raise FastrakError(f"units {units!r} are unknown; expected 'in' or 'cm'")
        self.binary = binary
        self.scale_m = INCH_M if units == "in" else CM_M
        self.output_lists = dict(output_lists or {1: OutputList()})
        self.stats = ParserStats()
        self._buffer = bytearray()
        # Per station: (record length, terminator, decoder); built once so that feeding
        # costs a dictionary lookup and one struct call per record.
        self._layouts: dict[int, tuple[int, int | None, object]] = {}
        for station, output_list in self.output_lists.items():
            self._layouts[ord(str(station))] = (
                output_list.record_length(binary),
                output_list.terminator,
                self._make_decoder(output_list),
            )
        # The longest record of any station, in bytes.
        self.longest_record_bytes = max(length for length, _, _ in self._layouts.values())
        self.record_rate_hz = RECORDS_PER_S / len(self.output_lists)  # per station
        self._agree_cos_half = math.cos(math.radians(EULER_AGREEMENT_DEG) / 2.0)

    def _make_decoder(self, output_list: OutputList):
        # Offsets of each numeric item inside a record, and what it means.
        fields: list[tuple[str, int, ItemLayout]] = []
        offset = 3
        for item in output_list.items:
            layout = ITEM_LAYOUTS[item]
            if layout.count == 0:
                offset += len(layout.fixed)
                continue
            fields.append((layout.name, offset, layout))
            offset += layout.count * (4 if self.binary else layout.ascii_width)
        structs = {layout.count: struct.Struct(f"<{layout.count}f") for _, _, layout in fields}
        return fields, structs

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """A record: "0", a configured station's digit, a status byte, then that
        station's output list (and its terminator, in ASCII)."""
        if end - start < 3:
            return NEED_MORE
        layout = self._layouts.get(buffer[start + 1])
        if layout is None or not _is_status_byte(buffer[start + 2]):
            return NOT_A_RECORD
        length, terminator, decoder = layout
        if end - start < length:
            return NEED_MORE
        if terminator is not None and buffer[start + length - 1] != terminator:
            return NOT_A_RECORD
        record = self._decode(bytes(buffer[start : start + length]), decoder)
        if record is not None:
            record = self._admit(record)
        if record is None:
            return NOT_A_RECORD
        return record, length

    def _decode(self, record: bytes, decoder) -> TrackerRecord | None:
        fields, structs = decoder
        position = None
        orientation = None
        euler = None
        try:
            for name, offset, layout in fields:
                if self.binary:
                    values = structs[layout.count].unpack_from(record, offset)
                else:
                    width = layout.ascii_width
                    values = tuple(
                        _parse_ascii_number(record, offset + i * width, width)
                        for i in range(layout.count)
                    )
                if not all(math.isfinite(v) for v in values):
                    return None
                if name == "position":
                    s = self.scale_m
                    position = (values[0] * s, values[1] * s, values[2] * s)
                elif name == "quaternion":
                    # The unit sends unit quaternions: anything else is a damaged or
                    # misaligned record that happened to pass the framing checks.
                    w, x, y, z = values
                    norm_squared = w * w + x * x + y * y + z * z
                    if abs(norm_squared - 1.0) > UNIT_TOLERANCE:
                        return None
                    orientation = quat_positive_w(quat_normalise(values))
                elif name == "euler":
                    if abs(values[1]) > MAX_ELEVATION_DEG:
                        return None
                    euler = values
        except ValueError:
            return None
        if euler is not None:
            from_euler = quat_from_euler_deg(*euler)
            if orientation is None:
                orientation = from_euler
            elif abs(sum(a * b for a, b in zip(orientation, from_euler, strict=True))) < (
                self._agree_cos_half
            ):
                # Both listed: one reading twice. A flip in either that keeps the framing
                # (and the quaternion a unit one) shows as the two disagreeing.
                self.stats.count_rejected("Euler angles and quaternion disagree")
                return None
        return TrackerRecord(record[1] - 48, position, orientation, chr(record[2]))


def _is_status_byte(byte: int) -> bool:
    # Space = OK; a letter = a warning (weak signal, out of range...).
    return byte == 32 or 65 <= byte <= 90 or 97 <= byte <= 122


_ASCII_NUMBER_BYTES = frozenset(b" +-.0123456789Ee")


def _parse_ascii_number(record: bytes, offset: int, width: int) -> float:
    field = record[offset : offset + width]
    if not _ASCII_NUMBER_BYTES.issuperset(field) or field.strip() == b"":
        raise ValueError(f"not a FASTRAK ASCII number: {field!r}")
    return float(field)


ERROR_RECORD = b"2 E *ERROR*\r\n"
"""What the unit answers to an unknown or malformed command."""
COMMAND_LETTERS = "FfUuCcPSW"
PARAMETER_COMMANDS = "Ol"
_PARAMETER_BYTES = frozenset(b"0123456789, ")
MAX_PARAMETER = 64  # the longest real parameter list is about 40 characters


def parse_command_stream(data: bytes) -> tuple[list[tuple[str, str]], bytes]:
    """Split host-to-device bytes into FASTRAK commands, for the emulator.

    Returns ``([(command letter, argument text), ...], unconsumed tail)``. Commands with
    parameters (``O``, ``l``) end with CR, LF or CR LF (the manual asks for CR; drivers
    send all three); single-letter commands stand alone; ``^Y`` (0x19) is reinitialise.
    An unknown letter, or a parameter command cut short by a byte that cannot be part
    of it, comes out as ``("E", what)``: the unit answers :data:`ERROR_RECORD`, and the
    next command is read at once (a partial command never holds up the ones after it).
    """
    commands: list[tuple[str, str]] = []
    index = 0
    length = len(data)
    while index < length:
        byte = data[index]
        letter = chr(byte)
        if letter in PARAMETER_COMMANDS:
            end = index + 1
            while end < length and data[end] in _PARAMETER_BYTES and end - index <= MAX_PARAMETER:
                end += 1
            if end == length and end - index <= MAX_PARAMETER:
                break  # the rest may still come
            argument = data[index + 1 : end].decode("ascii")
            if end < length and data[end] in b"\r\n":
                commands.append((letter, argument))
                index = end + 1
                if data[end] == 13 and index < length and data[index] == 10:
                    index += 1  # CR LF
                continue
            commands.append(("E", letter + argument))
            index = end
            continue
        if letter in COMMAND_LETTERS or byte == 0x19:
            commands.append(("^Y" if byte == 0x19 else letter, ""))
        elif byte not in b"\r\n ":
            # Line ends and spaces between commands are nothing; anything else is an
            # unknown command.
            commands.append(("E", repr(letter)))
        index += 1
    return commands, data[index:]


def init_commands(stations: dict[int, OutputList], *, binary: bool, units: str) -> list[bytes]:
    """What a reader sends to set a unit up: stop, units, format, stations, lists, stream."""
    commands = [b"c", b"u" if units == "cm" else b"U", b"f" if binary else b"F"]
    for station in range(1, MAX_STATIONS + 1):
        active = 1 if station in stations else 0
        commands.append(f"l{station},{active}\r".encode("ascii"))
    for station, output_list in sorted(stations.items()):
        items = ",".join(str(i) for i in output_list.items)
        commands.append(f"O{station},{items}\r".encode("ascii"))
    commands.append(b"C")
    return commands
