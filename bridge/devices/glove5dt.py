"""5DT Data Glove 5: sample frames and the single-letter commands.

Commands (19200 8N1): ``A`` init (the glove answers 0x55), ``G`` info (32 bytes starting
``"BR"``), ``C`` one sample, ``D`` stream. A frame is 0x80, thumb, index, middle, ring,
little (one byte each, value / 255 = bend), pitch, roll, checksum: 9 bytes; some units
add a 10th byte. The checksum algorithm is *unconfirmed*: this module assumes the sum of
bytes 1..7 modulo 256 and lets a reader choose ``checksum="none"`` (then frames are found
by the header byte and length alone) and ``frame_length=10``.
"""

from __future__ import annotations

from ..samples import NEED_MORE, NOT_A_RECORD, ParserStats, ResyncingParser, StrainRecord

HEADER = 0x80
INIT_REPLY = 0x55
FINGERS = ("thumb", "index", "middle", "ring", "little")
CHECKSUMS = ("sum", "none")


class GloveError(ValueError):
    """A 5DT glove setting that cannot be used."""


def frame_checksum(frame: bytes | bytearray) -> int:
    """Assumed checksum (*unconfirmed*): sum of the seven data bytes, modulo 256."""
    return sum(frame[1:8]) & 0xFF


def encode_frame(
    bends: tuple[float, ...], pitch: int = 128, roll: int = 128, *, frame_length: int = 9
) -> bytes:
    """A frame for five bends in [0, 1] (thumb to little finger)."""
    if len(bends) != 5:
        raise GloveError(f"got {len(bends)} bends; expected 5 (thumb, index, middle, ring, little)")
    data = bytes(max(0, min(255, round(b * 255.0))) for b in bends)
    frame = bytes((HEADER,)) + data + bytes((pitch & 0xFF, roll & 0xFF))
    frame += bytes((frame_checksum(frame + b"\0"),))
    return frame + b"\0" * (frame_length - 9)


def info_block(serial: str = "LUCY0001") -> bytes:
    """The 32-byte ``G`` reply: ``"BR"``, then glove type and serial text, zero padded."""
    text = f"BR5DT-DG5-R{serial}".encode("ascii")[:32]
    return text.ljust(32, b"\0")


class Glove5dtParser(ResyncingParser):
    """Incremental parser of 5DT Data Glove 5 frames; values come out as bend in [0, 1]."""

    record_start = HEADER

    def __init__(self, *, checksum: str = "sum", frame_length: int = 9) -> None:
        if checksum not in CHECKSUMS:
            raise GloveError(f"checksum {checksum!r} is unknown; expected 'sum' or 'none'")
        if frame_length not in (9, 10):
            raise GloveError(f"frame_length {frame_length} is unknown; expected 9 or 10")
        self.check = checksum == "sum"
        self.frame_length = frame_length
        self.stats = ParserStats()
        self._buffer = bytearray()

    def _read_record(self, buffer: bytearray, start: int, end: int):
        """A frame of the configured length whose checksum (if any) matches and whose
        bend values are plausible."""
        length = self.frame_length
        if end - start < length:
            return NEED_MORE
        frame = buffer[start : start + length]
        if self.check and frame[8] != frame_checksum(frame):
            return NOT_A_RECORD
        record = self._admit(StrainRecord(tuple(b / 255.0 for b in frame[1:6])))
        if record is None:
            return NOT_A_RECORD
        return record, length
