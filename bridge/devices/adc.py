"""A simple ADC board that prints one line per sample: comma-separated channel values.

Example line for nine channels at 10 bits: ``512,1023,0,300,301,302,303,304,10\\r\\n``.
Values are divided by ``full_scale`` (1023 for a 10-bit converter) so that they mean the
same as the glove's bend values. A line with the wrong number of values, or anything but
numbers, is dropped and counted; so is a line longer than :data:`MAX_LINE` bytes (a board
that lost its line ends must not grow the buffer). A value outside 0..full_scale cannot
come from the converter (a damaged line): the line is refused and counted in
``stats.rejected``, as is a line whose values jump further than :data:`LIMITS` allow.
"""

from __future__ import annotations

from ..samples import ParserStats, Plausibility, StrainLimits, StrainRecord

MAX_LINE = 256
# Only plain decimal numbers: float() would also take "nan", "inf" and "1_000".
_NUMBER_BYTES = frozenset(b"+-.0123456789eE")
LIMITS = StrainLimits(max_step=0.6)


class AdcError(ValueError):
    """An ADC setting that cannot be used."""


def encode_line(values: tuple[float, ...], full_scale: float = 1023.0) -> bytes:
    """One line for values in [0, 1], written as integers the way a board prints them."""
    raws = (str(round(max(0.0, min(1.0, v)) * full_scale)) for v in values)
    return (",".join(raws) + "\r\n").encode("ascii")


class AdcParser:
    """Incremental parser of comma-separated ADC lines (``channels`` values per line)."""

    def __init__(self, channels: int = 9, full_scale: float = 1023.0) -> None:
        if not 1 <= channels <= 64:
            raise AdcError(f"channels={channels} is out of range; expected 1..64")
        if not full_scale > 0:
            raise AdcError(f"full_scale={full_scale} must be a positive number")
        self.channels = channels
        self.full_scale = float(full_scale)
        self.stats = ParserStats()
        self._buffer = bytearray()
        self._overlong = False
        self._plausibility = Plausibility(self.stats, strain=LIMITS)

    @property
    def pending_bytes(self) -> int:
        """Bytes held of a line not ended yet (never more than :data:`MAX_LINE`)."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[StrainRecord]:
        self.stats.bytes_seen += len(data)
        buffer = self._buffer
        buffer += data
        records: list[StrainRecord] = []
        start = 0
        while True:
            end = buffer.find(b"\n", start)
            if end < 0:
                break
            line = bytes(buffer[start:end])
            start = end + 1
            if self._overlong:
                self._overlong = False
                self.stats.count_error("line too long", len(line) + 1)
                continue
            record = self._parse(line)
            if record is None:
                self.stats.count_error("bad line", len(line) + 1)
                continue
            self._plausibility.stats = self.stats
            record = self._plausibility.check(record)
            if record is not None:
                records.append(record)
        del buffer[:start]
        if len(buffer) > MAX_LINE:
            self.stats.bytes_skipped += len(buffer)
            buffer.clear()
            self._overlong = True
        self.stats.records += len(records)
        return records

    def _parse(self, line: bytes) -> StrainRecord | None:
        text = line.strip(b"\r \t")
        if not text or len(text) > MAX_LINE:
            return None
        parts = text.split(b",")
        if len(parts) != self.channels:
            return None
        if not all(_NUMBER_BYTES.issuperset(p.strip()) and p.strip() for p in parts):
            return None
        try:
            raws = [float(p) for p in parts]
        except ValueError:
            return None
        scale = self.full_scale
        # Out-of-range values stay as they are: the plausibility check refuses them.
        return StrainRecord(tuple(raw / scale for raw in raws))
