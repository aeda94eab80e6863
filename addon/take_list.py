"""What each take file holds, read without Blender: behind ``lucy takes``.

No bpy here. A take is read through the same modules the bake reads it with
(``common.take`` for the records, ``common.wire.decode_batch`` for the frames), so the
listing counts the frames the bake would key. For each take: its slate (from the file
name ``SLATE_HH-MM-SS-FF.take``), the timecode of its first and last frame in capture
order (frames since midnight at the take's rate, labelled ``HH:MM:SS:FF`` or ``;FF``),
the frames, the capture span in seconds, the wire versions of its frames and the
performer ids its frames carry (wire v2; a take of v1 frames says none).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common import take as take_file
from ..common import wire
from ..common.timecode import Rate, Timecode

TAKE_NAME = re.compile(r"(?P<slate>.+)_(?P<timecode>[0-9]{2}(?:-[0-9]{2}){3})(?:_[0-9]+)?\.take")
"""A take named by the bridge (``common.take.take_file_name``): ``SLATE_HH-MM-SS-FF.take``,
``_2``, ``_3``... before ``.take`` for a second take in the same frame."""

NO_TIMECODE = "no timecode"


@dataclass(frozen=True)
class TakeInfo:
    """One take file as listed.

    ``frames``: the complete frames (the bake's count); ``duration_s``: seconds from the
    first frame's capture to the last's; ``start`` and ``end``: the timecodes of the first
    and last frame that has one, in capture order (None: no frame has a timecode, as in
    every take recorded before wire v2); ``untimed``: frames without a timecode;
    ``wire_versions``: the versions of the frames' datagrams; ``performers``: the
    performer ids the v2 frames carry (None when no frame is v2); ``damage``: what reading
    found besides frames (a torn tail, skipped records), empty when nothing."""

    path: Path
    slate: str | None
    frames: int
    duration_s: float
    start: Timecode | None
    end: Timecode | None
    untimed: int
    wire_versions: tuple[int, ...]
    performers: tuple[int, ...] | None
    damage: str = ""

    @property
    def rate(self) -> Rate | None:
        return None if self.start is None else self.start.rate

    @property
    def timecode_frames(self) -> int:
        """Timecode frames from the first frame's to the last's, both counted (0 without
        timecode): the take's frame count when it was recorded at its timecode rate with no
        frame lost. A take that runs past midnight counts on into the next day."""
        if self.start is None or self.end is None:
            return 0
        return (self.end.frame - self.start.frame) % self.start.rate.frames_per_day + 1

    def to_json(self) -> dict:
        """The take as plain JSON values (``lucy takes --json``): the timecode keys as in
        ``lucy-bridge dump --json``'s summary."""
        return {
            "file": str(self.path),
            "slate": self.slate,
            "timecode_start": None if self.start is None else str(self.start),
            "timecode_end": None if self.end is None else str(self.end),
            "timecode_rate": None if self.rate is None else str(self.rate),
            "timecode_frames": self.timecode_frames,
            "frames": self.frames,
            "untimed_frames": self.untimed,
            "duration_s": round(self.duration_s, 6),
            "wire_versions": list(self.wire_versions),
            "performers": None if self.performers is None else list(self.performers),
            "damage": self.damage or None,
            "error": None,
        }


@dataclass(frozen=True)
class TakeProblem:
    """A path that is not a usable take (or a folder without takes): ``error`` names the
    path and what is wrong."""

    path: Path
    error: str

    def to_json(self) -> dict:
        return {"file": str(self.path), "error": self.error}


def slate_of(path: Path) -> str | None:
    """The slate of a take named ``SLATE_HH-MM-SS-FF.take``; None for another name."""
    match = TAKE_NAME.fullmatch(Path(path).name)
    return None if match is None else match["slate"]


def _damage(report: take_file.TakeReport) -> str:
    notes = []
    if report.truncated_bytes:
        notes.append(f"{report.truncated_bytes} bytes of a torn last record")
    if report.corrupt_records:
        notes.append(f"{report.corrupt_records} corrupt records skipped")
    if report.bad_frames:
        notes.append(f"{report.bad_frames} undecodable frames")
    if report.header_damage:
        notes.append(report.header_damage)
    return "; ".join(notes)


def read_take_info(path: str | Path) -> TakeInfo:
    """Read one take file into a :class:`TakeInfo`. Raises ``common.take.TakeError``
    naming the file: not a take, unreadable, or frames at two timecode rates."""
    path = Path(path)
    take = take_file.load(path, decode_frames=False)
    batch = wire.decode_batch(take.datagrams)
    take.report.bad_frames += len(batch.rejected)
    rejected = set(batch.rejected)
    versions = np.array(
        [d[4] for i, d in enumerate(take.datagrams) if i not in rejected], dtype=np.uint8
    )
    named = {"path": path, "slate": slate_of(path), "damage": _damage(take.report)}
    if len(batch) == 0:  # a take cut before its first frame
        return TakeInfo(
            **named,
            frames=0,
            duration_s=0.0,
            start=None,
            end=None,
            untimed=0,
            wire_versions=(),
            performers=None,
        )
    capture = batch.capture_time_ns
    timed = np.flatnonzero(batch.timecode_rate != wire.RATE_NONE)
    codes = sorted({int(c) for c in batch.timecode_rate[timed]})
    if len(codes) > 1:
        rates = " and ".join(str(wire.RATE_BY_CODE[c]) for c in codes)
        raise take_file.TakeError(
            f"{path}: its frames carry timecode at {rates}; a take has one timecode rate"
        )
    start = end = None
    if len(timed):
        order = timed[np.argsort(capture[timed], kind="stable")]
        start, end = batch.timecode(int(order[0])), batch.timecode(int(order[-1]))
    v2 = versions >= wire.VERSION
    performers = tuple(int(p) for p in np.unique(batch.performer[v2])) if v2.any() else None
    return TakeInfo(
        **named,
        frames=len(batch),
        duration_s=float(capture.max() - capture.min()) / 1e9,
        start=start,
        end=end,
        untimed=len(batch) - len(timed),
        wire_versions=tuple(int(v) for v in np.unique(versions)),
        performers=performers,
    )


def take_paths(paths: list[str | Path]) -> list[Path | TakeProblem]:
    """The take files ``paths`` name, in order: a file as given, a folder's ``*.take``
    files (not its subfolders) in name order; a folder without any, or a path that does
    not exist, is a :class:`TakeProblem`."""
    out: list[Path | TakeProblem] = []
    for given in paths:
        path = Path(given)
        if path.is_dir():
            found = sorted(p for p in path.glob("*.take") if p.is_file())
            if not found:
                out.append(TakeProblem(path, f"{path}: a folder with no .take files"))
            out.extend(found)
        elif path.exists():
            out.append(path)
        else:
            out.append(TakeProblem(path, f"{path}: no such take file or folder"))
    return out


def list_takes(paths: list[str | Path]) -> list[TakeInfo | TakeProblem]:
    """Every take ``paths`` name (:func:`take_paths`), read, in order; a file that is not
    a usable take is a :class:`TakeProblem` in its place and the rest are still read."""
    out: list[TakeInfo | TakeProblem] = []
    for entry in take_paths(paths):
        if isinstance(entry, TakeProblem):
            out.append(entry)
            continue
        try:
            out.append(read_take_info(entry))
        except take_file.TakeError as error:
            out.append(TakeProblem(entry, str(error)))
    return out


TABLE_COLUMNS = ("file", "slate", "start", "end", "rate", "tc frames", "frames", "duration")
TABLE_COLUMNS += ("wire", "performers", "notes")
"""The table's columns: "tc frames" the timecode frames spanned (a clip's duration in the
timeline), "frames" the take's frames (at the bridge's rate), "wire" the frames' wire
versions."""


def _row(info: TakeInfo) -> tuple[str, ...]:
    if info.start is None:
        start, end, rate = NO_TIMECODE, "", ""
    else:
        start, end, rate = str(info.start), str(info.end), str(info.rate)
    notes = [info.damage] if info.damage else []
    if info.start is not None and info.untimed:
        notes.insert(0, f"{info.untimed} frames without timecode")
    performers = "-" if info.performers is None else ",".join(map(str, info.performers))
    return (
        str(info.path),
        info.slate or "-",
        start,
        end,
        rate,
        str(info.timecode_frames) if info.start is not None else "",
        str(info.frames),
        f"{info.duration_s:.2f} s",
        ",".join(map(str, info.wire_versions)) or "-",
        performers,
        "; ".join(notes),
    )


def format_table(takes: list[TakeInfo]) -> str:
    """The takes as a table of aligned columns (:data:`TABLE_COLUMNS`), one line each;
    the counts and the duration right-aligned."""
    rows = [TABLE_COLUMNS, *(_row(info) for info in takes)]
    widths = [max(len(row[c]) for row in rows) for c in range(len(TABLE_COLUMNS))]
    right = {TABLE_COLUMNS.index(c) for c in ("tc frames", "frames", "duration")}
    lines = []
    for row in rows:
        cells = [
            cell.rjust(width) if c in right else cell.ljust(width)
            for c, (cell, width) in enumerate(zip(row, widths, strict=True))
        ]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)
