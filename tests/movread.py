"""A minimal QuickTime (.mov) reader for tests: the video track's sample table, read from
the file's atoms, so frame count, rate and codec are checked without Blender's decoder.

QuickTime File Format (Apple, "QTFF"): a file is a list of atoms, each a 32-bit big-endian
size (bytes, header included; 1 means a 64-bit size follows the type) and a four-byte
type; ``moov`` holds one ``trak`` per track, whose ``mdia/minf/stbl`` holds the sample
description (``stsd``), the time-to-sample table (``stts``: runs of sample count and
duration in the media's timescale) and the sample sizes (``stsz``).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

CONTAINERS = {b"moov", b"trak", b"mdia", b"minf", b"stbl", b"udta", b"edts", b"dinf"}


@dataclass(frozen=True)
class VideoTrack:
    codec: str  # the sample description's four-character code: "rle ", "png ", "FFV1"...
    width: int  # pixels
    height: int  # pixels
    depth: int  # bits per pixel the sample description declares (32: with alpha)
    timescale: int  # media time units per second
    durations: tuple[tuple[int, int], ...]  # stts runs: (sample count, duration in units)
    frames: int  # samples in stsz

    @property
    def rate(self) -> Fraction:
        """Frames per second, exact, when every sample has one duration."""
        (_count, duration), *rest = self.durations
        if rest:
            raise ValueError(f"samples of several durations: {self.durations}")
        return Fraction(self.timescale, duration)


def _atoms(data: bytes, start: int, end: int):
    pos = start
    while pos + 8 <= end:
        size, kind = struct.unpack(">I4s", data[pos : pos + 8])
        header = 8
        if size == 1:
            size = struct.unpack(">Q", data[pos + 8 : pos + 16])[0]
            header = 16
        elif size == 0:
            size = end - pos
        if size < header or pos + size > end:
            raise ValueError(f"atom {kind!r} at byte {pos}: size {size} runs past its parent")
        yield kind, pos + header, pos + size
        pos += size


def atom_tree(data: bytes, start: int = 0, end: int | None = None) -> dict:
    """``{type: [children dict or (start, end) of the body], ...}`` for the container atoms."""
    tree: dict = {}
    for kind, body, stop in _atoms(data, start, len(data) if end is None else end):
        value = atom_tree(data, body, stop) if kind in CONTAINERS else (body, stop)
        tree.setdefault(kind, []).append(value)
    return tree


def read_video_track(path: Path) -> VideoTrack:
    """The first video track (handler ``vide``) of the QuickTime file at ``path``."""
    data = Path(path).read_bytes()
    for trak in atom_tree(data)[b"moov"][0][b"trak"]:
        mdia = trak[b"mdia"][0]
        body, _ = mdia[b"hdlr"][0]
        if data[body + 8 : body + 12] != b"vide":
            continue
        body, _ = mdia[b"mdhd"][0]
        version = data[body]
        timescale = struct.unpack(">I", data[body + (20 if version else 12) :][:4])[0]
        stbl = mdia[b"minf"][0][b"stbl"][0]
        body, _ = stbl[b"stsd"][0]
        entry = body + 8  # version/flags, entry count
        codec = data[entry + 4 : entry + 8].decode("latin-1")
        width, height = struct.unpack(">HH", data[entry + 32 : entry + 36])
        depth = struct.unpack(">H", data[entry + 82 : entry + 84])[0]
        body, _ = stbl[b"stts"][0]
        count = struct.unpack(">I", data[body + 4 : body + 8])[0]
        runs = tuple(
            struct.unpack(">II", data[body + 8 + 8 * i : body + 16 + 8 * i]) for i in range(count)
        )
        body, _ = stbl[b"stsz"][0]
        frames = struct.unpack(">I", data[body + 8 : body + 12])[0]
        return VideoTrack(codec, width, height, depth, timescale, runs, frames)
    raise ValueError(f"{path}: no video track")
