"""Ascension Flock of Birds: records on the Fast Bird Bus, and the commands that set it up.

Every 16-bit word goes out as two bytes, low byte first, with 7 data bits each; only the
first byte of a record has bit 7 set (the phasing bit), which is how a reader finds the
start of a record. A word decodes as ``((lo & 0x7F) << 1 | hi << 8) << 1`` read as a
signed 16-bit number with 14 significant bits. In group mode each bird's record is
followed by one address byte (bit 7 clear).

Scales: position = word * FS / 32768 inches (FS = 36 or 72); angles = word * 180 / 32768
degrees in the order azimuth (Z), elevation (Y), roll (X); quaternion = word / 32768 with
q0 the scalar. The transmitter frame is X forward, Y right, Z down.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

from ...common.rotation_floats import quat_from_euler_deg, quat_normalise, quat_positive_w
from ..samples import (
    NEED_MORE,
    NOT_A_RECORD,
    ParserStats,
    ResyncingParser,
    TrackerLimits,
    TrackerRecord,
)

INCH_M = 0.0254
MAX_ELEVATION_DEG = 90.1
UNIT_TOLERANCE = 0.02  # |q|^2 - 1 of a quaternion as sent (14 bits per component)
MAX_BIRDS = 14
MEASUREMENT_RATE_HZ = 103.3
"""The birds' measurement rate at power-on (cycles a second; the bridge's set-up leaves
it unchanged): every cycle carries every bird."""
LIMITS = TrackerLimits(
    max_range_m=3.7, max_step_m=0.5, max_turn_deg=90.0, unit_tolerance=UNIT_TOLERANCE
)
"""A bird's plausible readings: within 144 in (the extended-range transmitter) of the
transmitter, at most 0.5 m and 90 degrees between two records of one bird."""

# Single-byte commands (ASCII letters as the manual writes them).
CMD_POINT = b"B"
CMD_STREAM = b"@"
CMD_POSITION = b"V"
CMD_ANGLES = b"W"
CMD_MATRIX = b"X"
CMD_POSITION_ANGLES = b"Y"
CMD_POSITION_MATRIX = b"Z"
CMD_QUATERNION = b"\\"
CMD_POSITION_QUATERNION = b"]"
CMD_HEMISPHERE = b"L"
CMD_CHANGE_VALUE = b"P"
CMD_EXAMINE_VALUE = b"O"
ADDRESS_PREFIX = 0xF0

PARAM_POSITION_SCALING = 3
PARAM_GROUP_MODE = 35
PARAM_FBB_STATUS = 36
PARAM_AUTO_CONFIG = 50

# Hemisphere command: axis byte and sign byte (forward = +X is the usual choice).
HEMISPHERES = {
    "forward": (0x00, 0x00),
    "aft": (0x00, 0x01),
    "upper": (0x0C, 0x01),
    "lower": (0x0C, 0x00),
    "left": (0x06, 0x01),
    "right": (0x06, 0x00),
}


class FlockError(ValueError):
    """A Flock setting that cannot be used (names the setting and the expected form)."""


@dataclass(frozen=True)
class DataMode:
    """One record layout: its command byte, words, and what the words mean."""

    name: str
    command: bytes
    words: int
    has_position: bool
    has_angles: bool
    has_quaternion: bool


DATA_MODES = {
    "position": DataMode("position", CMD_POSITION, 3, True, False, False),
    "angles": DataMode("angles", CMD_ANGLES, 3, False, True, False),
    "position_angles": DataMode("position_angles", CMD_POSITION_ANGLES, 6, True, True, False),
    "quaternion": DataMode("quaternion", CMD_QUATERNION, 4, False, False, True),
    "position_quaternion": DataMode(
        "position_quaternion", CMD_POSITION_QUATERNION, 7, True, False, True
    ),
}
MODES_BY_COMMAND = {mode.command: mode for mode in DATA_MODES.values()}


def check_scale(scale_in: int) -> int:
    if scale_in not in (36, 72):
        raise FlockError(f"position scale {scale_in} is unknown; expected 36 or 72 (inches)")
    return scale_in


def _build_word_table() -> list[int]:
    # Index: the two wire bytes read as one little-endian uint16 (lo | hi << 8), with the
    # phasing bit of lo already cleared by the mask below; value: the signed word.
    table = [0] * 65536
    for raw in range(65536):
        lo = raw & 0x7F
        hi = (raw >> 8) & 0xFF
        word = (((lo << 1) | (hi << 8)) << 1) & 0xFFFF
        table[raw] = word - 65536 if word >= 32768 else word
    return table


WORD_TABLE = _build_word_table()


def decode_word(lo: int, hi: int) -> int:
    """Signed 16-bit value of one word from its two wire bytes (low byte first)."""
    return WORD_TABLE[lo | (hi << 8)]


def encode_word(value: int, *, first: bool = False) -> bytes:
    """Two wire bytes for a signed 16-bit value (its 2 low bits are lost, as on the wire).

    ``first`` sets the phasing bit: only the first byte of a record carries it.
    """
    unsigned = max(-32768, min(32767, int(value))) & 0xFFFF
    lo = (unsigned >> 2) & 0x7F
    hi = (unsigned >> 9) & 0x7F
    return bytes((lo | 0x80 if first else lo, hi))


def _scaled(value: float, full_scale: float) -> int:
    return round(value * 32768.0 / full_scale)


def encode_record(
    mode: DataMode,
    *,
    position_in: tuple[float, float, float] = (0.0, 0.0, 0.0),
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quaternion: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    scale_in: int = 36,
    address: int | None = None,
) -> bytes:
    """One bird's record. ``position_in`` in inches (saturates at the full scale), angles in
    degrees (azimuth, elevation, roll), quaternion (w, x, y, z). ``address`` appends the
    group-mode address byte."""
    words: list[int] = []
    if mode.has_position:
        words.extend(_scaled(v, scale_in) for v in position_in)
    if mode.has_angles:
        words.extend(_scaled(v, 180.0) for v in euler_deg)
    if mode.has_quaternion:
        words.extend(_scaled(v, 1.0) for v in quaternion)
    out = b"".join(encode_word(w, first=(i == 0)) for i, w in enumerate(words))
    if address is not None:
        if not 1 <= address <= MAX_BIRDS:
            raise FlockError(f"bird address {address} is out of range; expected 1..{MAX_BIRDS}")
        out += bytes((address,))
    return out


_PHASING = re.compile(rb"[\x80-\xff]")


class FlockParser(ResyncingParser):
    """Incremental parser for Flock records from one serial port.

    ``modes`` maps bird address to its :class:`DataMode` (all birds of a flock in group
    mode, or ``{address: mode}`` for a bird talked to alone). ``group`` says whether the
    address byte follows each record. Positions come out in metres (transmitter frame),
    orientations as (w, x, y, z). Without group mode the single bird's address is the
    only key of ``modes``.
    """

    tracker_limits = LIMITS

    def __init__(
        self,
        modes: dict[int, DataMode],
        *,
        scale_in: int = 36,
        group: bool = True,
    ) -> None:
        if not modes:
            raise FlockError("no birds given; expected at least one bird address 1..14")
        if not group and len(modes) != 1:
            raise FlockError("without group mode one port reads one bird; got several")
        self.scale_m = check_scale(scale_in) * INCH_M / 32768.0
        self.modes = dict(modes)
        self.group = group
        self.stats = ParserStats()
        self._buffer = bytearray()
        # Group mode: the address byte says which bird, so the record length must be
        # known before reading it; birds in one flock may use different modes, so try
        # each distinct length (shortest first is wrong: a long record's prefix passes).
        self._lengths = sorted({m.words * 2 for m in self.modes.values()}, reverse=True)
        # The longest record read, in bytes (with its address byte in group mode).
        self.longest_record_bytes = self._lengths[0] + (1 if group else 0)
        self._structs = {n: struct.Struct(f"<{n // 2}H") for n in self._lengths}
        self._single_address = next(iter(self.modes)) if not group else None

    def _find_start(self, buffer: bytearray, start: int, end: int) -> int:
        # A record starts at the byte with the phasing bit (the only one that has it).
        match = _PHASING.search(buffer, start, end)
        return -1 if match is None else match.start()

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """A record of one of the flock's lengths (longest first) that decodes and is
        plausible; the address byte follows it in group mode."""
        extra = 1 if self.group else 0
        waiting = False
        for length in self._lengths:
            total = length + extra
            if end - start < total:
                waiting = True
                continue
            # A later phasing bit inside the record means this record was cut short.
            if _PHASING.search(buffer, start + 1, start + total):
                continue
            record = self._decode(buffer, start, length)
            if record is not None:
                record = self._admit(record)
            if record is not None:
                return record, total
        if waiting and not self._cut_short(buffer, start, end):
            return NEED_MORE
        return NOT_A_RECORD

    def _cut_short(self, buffer: bytearray, start: int, end: int) -> bool:
        # Another phasing bit before the data ran out: the partial record can never finish.
        return _PHASING.search(buffer, start + 1, end) is not None

    def _decode(self, buffer: bytearray, start: int, length: int) -> TrackerRecord | None:
        if self.group:
            address = buffer[start + length]
            mode = self.modes.get(address)
            if mode is None or mode.words * 2 != length:
                return None
        else:
            address = self._single_address
            mode = self.modes[address]
        raw = self._structs[length].unpack_from(buffer, start)
        table = WORD_TABLE
        words = [table[w] for w in raw]
        position = None
        orientation = None
        index = 0
        if mode.has_position:
            s = self.scale_m
            position = (words[0] * s, words[1] * s, words[2] * s)
            index = 3
        # Physical limits reject a record shifted by a lost or inserted byte that still
        # happens to end on a valid-looking address byte: elevation stays within +-90
        # degrees, and a quaternion the bird sends is of unit length (to 14 bits).
        if mode.has_angles:
            k = 180.0 / 32768.0
            elevation = words[index + 1] * k
            if abs(elevation) > MAX_ELEVATION_DEG:
                return None
            orientation = quat_from_euler_deg(words[index] * k, elevation, words[index + 2] * k)
        elif mode.has_quaternion:
            q = (words[index], words[index + 1], words[index + 2], words[index + 3])
            norm_squared = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) / 2.0**30
            if abs(norm_squared - 1.0) > UNIT_TOLERANCE:
                return None
            orientation = quat_positive_w(quat_normalise(q))
        return TrackerRecord(address, position, orientation, " ")


def bird_command(address: int | None, command: bytes) -> bytes:
    """``command`` sent to one bird (``0xF0 + address`` prefix), or to the host's bird."""
    if address is None:
        return command
    if not 1 <= address <= MAX_BIRDS:
        raise FlockError(f"bird address {address} is out of range; expected 1..{MAX_BIRDS}")
    return bytes((ADDRESS_PREFIX + address,)) + command


def change_value(parameter: int, *values: int) -> bytes:
    """``P`` command: parameter number then its value bytes (words already split LSB
    first by the caller)."""
    return CMD_CHANGE_VALUE + bytes((parameter, *values))


def init_sequence(
    birds: int, mode: DataMode, *, scale_in: int, hemisphere: str = "forward"
) -> list[tuple[bytes, float]]:
    """(bytes, pause after in seconds) a reader sends after the RTS reset:
    auto-configure for ``birds`` units, each bird's data mode, hemisphere and position
    scaling, group mode on, then stream."""
    if not 1 <= birds <= MAX_BIRDS:
        raise FlockError(f"birds={birds} is out of range; expected 1..{MAX_BIRDS}")
    if hemisphere not in HEMISPHERES:
        raise FlockError(
            f"hemisphere {hemisphere!r} is unknown; expected one of {', '.join(HEMISPHERES)}"
        )
    scale_word = 0 if check_scale(scale_in) == 36 else 1
    axis, sign = HEMISPHERES[hemisphere]
    steps: list[tuple[bytes, float]] = [(change_value(PARAM_AUTO_CONFIG, birds), 0.35)]
    for address in range(1, birds + 1):
        steps.append((bird_command(address, mode.command), 0.0))
        steps.append((bird_command(address, CMD_HEMISPHERE + bytes((axis, sign))), 0.0))
        steps.append(
            (bird_command(address, change_value(PARAM_POSITION_SCALING, scale_word, 0)), 0.0)
        )
    steps.append((change_value(PARAM_GROUP_MODE, 1), 0.0))
    steps.append((CMD_STREAM, 0.0))
    return steps
