"""FreeD camera tracking, message D1 (29 bytes), and the D0 poll message.

Layout (big-endian): type 0xD1, camera id, pan, tilt, roll (signed 24-bit, 1/32768
degree), X, Y, Z (signed 24-bit, 1/64 mm), zoom, focus (unsigned 24-bit raw counts),
16 spare/user bits, checksum = (0x40 - sum of bytes 0..27) mod 256. Axes: right-handed,
Z up; pan from +Y, positive clockwise seen from above; tilt positive up; roll positive
clockwise seen from behind.
"""

from __future__ import annotations

from ..samples import NEED_MORE, NOT_A_RECORD, CameraRecord, ParserStats, ResyncingParser

D1 = 0xD1
D0 = 0xD0
D1_LENGTH = 29
D0_LENGTH = 4
ANY_CAMERA = 0xFF
ANGLE_UNITS_PER_DEG = 32768.0
POSITION_UNITS_PER_M = 64000.0  # 1/64 mm


class FreedError(ValueError):
    """A FreeD message that cannot be used; names the byte and the expected form."""


def checksum(message: bytes | bytearray | memoryview) -> int:
    """FreeD checksum of every byte but the last: 0x40 minus their sum, modulo 256."""
    return (0x40 - sum(message[:-1])) & 0xFF


def _signed24(b: bytes | bytearray, offset: int) -> int:
    value = (b[offset] << 16) | (b[offset + 1] << 8) | b[offset + 2]
    return value - (1 << 24) if value & 0x800000 else value


def _unsigned24(b: bytes | bytearray, offset: int) -> int:
    return (b[offset] << 16) | (b[offset + 1] << 8) | b[offset + 2]


def _pack_signed24(value: float, scale: float, field: str) -> bytes:
    raw = round(value * scale)
    if not -(1 << 23) <= raw < (1 << 23):
        raise FreedError(f"{field} {value} does not fit a signed 24-bit FreeD field")
    return (raw & 0xFFFFFF).to_bytes(3, "big")


def encode_d1(record: CameraRecord) -> bytes:
    """The 29-byte D1 message for one camera reading (units as in :class:`CameraRecord`)."""
    for name, value in (("zoom", record.zoom), ("focus", record.focus)):
        if not 0 <= value < (1 << 24):
            raise FreedError(f"{name} {value} does not fit an unsigned 24-bit FreeD field")
    x, y, z = record.position
    body = b"".join(
        (
            bytes((D1, record.camera_id & 0xFF)),
            _pack_signed24(record.pan, ANGLE_UNITS_PER_DEG, "pan"),
            _pack_signed24(record.tilt, ANGLE_UNITS_PER_DEG, "tilt"),
            _pack_signed24(record.roll, ANGLE_UNITS_PER_DEG, "roll"),
            _pack_signed24(x, POSITION_UNITS_PER_M, "X"),
            _pack_signed24(y, POSITION_UNITS_PER_M, "Y"),
            _pack_signed24(z, POSITION_UNITS_PER_M, "Z"),
            record.zoom.to_bytes(3, "big"),
            record.focus.to_bytes(3, "big"),
            (record.user & 0xFFFF).to_bytes(2, "big"),
        )
    )
    return body + bytes((checksum(body + b"\0"),))


def decode_d1(message: bytes | bytearray) -> CameraRecord:
    """Decode one D1 message; raises :class:`FreedError` naming the bad byte."""
    if len(message) != D1_LENGTH:
        raise FreedError(f"D1 message is {len(message)} bytes; expected {D1_LENGTH}")
    if message[0] != D1:
        raise FreedError(f"byte 0 is 0x{message[0]:02X}; expected 0xD1 (message type)")
    expected = checksum(message)
    if message[28] != expected:
        raise FreedError(f"byte 28 (checksum) is 0x{message[28]:02X}; expected 0x{expected:02X}")
    return CameraRecord(
        camera_id=message[1],
        pan=_signed24(message, 2) / ANGLE_UNITS_PER_DEG,
        tilt=_signed24(message, 5) / ANGLE_UNITS_PER_DEG,
        roll=_signed24(message, 8) / ANGLE_UNITS_PER_DEG,
        position=(
            _signed24(message, 11) / POSITION_UNITS_PER_M,
            _signed24(message, 14) / POSITION_UNITS_PER_M,
            _signed24(message, 17) / POSITION_UNITS_PER_M,
        ),
        zoom=_unsigned24(message, 20),
        focus=_unsigned24(message, 23),
        user=(message[26] << 8) | message[27],
    )


def encode_d0(camera_id: int = ANY_CAMERA, command: int = D1) -> bytes:
    """Poll message ``D0 <id> <cmd> <checksum>`` asking for one ``command`` message."""
    body = bytes((D0, camera_id & 0xFF, command & 0xFF))
    return body + bytes((checksum(body + b"\0"),))


class FreedParser(ResyncingParser):
    """FreeD D1 messages from a byte stream (RS-422) or from datagrams.

    On a stream, a message starts at 0xD1 and must pass its checksum; otherwise one byte
    is dropped and the hunt goes on. :meth:`feed_datagram` takes one UDP payload, which
    may hold several messages back to back; anything else in it is counted and dropped.
    ``camera_id`` filters messages (0xFF accepts every camera).
    """

    record_start = D1

    def __init__(self, camera_id: int = ANY_CAMERA) -> None:
        self.camera_id = camera_id
        self.stats = ParserStats()
        self._buffer = bytearray()

    def _accept(self, record: CameraRecord) -> bool:
        return self.camera_id in (ANY_CAMERA, record.camera_id)

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """A D1 message that passes its checksum and is plausible (None when it is
        another camera's: consumed, in sync, not delivered)."""
        if end - start < D1_LENGTH:
            return NEED_MORE
        message = bytes(buffer[start : start + D1_LENGTH])
        if message[28] != checksum(message):
            return NOT_A_RECORD
        record = self._admit(decode_d1(message), key=message[1])
        if record is None:
            return NOT_A_RECORD
        return (record if self._accept(record) else None), D1_LENGTH

    def feed_datagram(self, datagram: bytes) -> list[CameraRecord]:
        """One UDP payload: a sender puts one D1 message at its start, one datagram per
        video frame. Anything else is counted and dropped: a datagram that does not start
        with a message that checks (hunting through junk would let 1 in 256 false
        messages through the one-byte checksum), and whatever follows the message (more
        messages included: a datagram must not become many frames)."""
        self.stats.bytes_seen += len(datagram)
        self._buffer.clear()
        if len(datagram) < D1_LENGTH:
            self.stats.count_error("datagram shorter than a D1 message", len(datagram))
            return []
        message = bytes(datagram[:D1_LENGTH])
        if message[0] != D1 or message[28] != checksum(message):
            self.stats.count_error("datagram does not start with a D1 message", len(datagram))
            return []
        extra = len(datagram) - D1_LENGTH
        if extra:
            reason = (
                "extra messages in one datagram"
                if datagram[D1_LENGTH] == D1
                else "bytes after the D1 message"
            )
            self.stats.count_error(reason, extra)
        record = self._admit(decode_d1(message), key=message[1])
        if record is None or not self._accept(record):
            return []
        self.stats.records += 1
        return [record]
