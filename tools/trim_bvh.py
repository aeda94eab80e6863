"""Trim a BVH clip to the frames that matter, keeping its header byte for byte.

The committed test clips under ``bench/data/mocap/`` are cut from CMU takes with this tool
(``bench/data/mocap/SOURCES.md`` lists each cut). Only the motion rows change: a range of
them is kept, optionally every ``step``-th one (120 Hz to 60 Hz with ``--step 2``), and the
two numbers of the ``MOTION`` section follow: ``Frames:`` (the rows kept) and
``Frame Time:`` (seconds per row, multiplied by ``step``, written with the original's
number of decimals). The ``HIERARCHY`` section, every row's text and the line endings
(LF or CRLF) are kept as they are.

Rows are counted from 0: row 0 is the first motion row of the input. ``--keep-first``
also keeps row 0 ahead of the range: in the MotionBuilder ("mb2") and Daz conversions of
the CMU database row 0 is a T-pose or rest pose, not capture, and the ``bvh://``
performer drops it (``drop_first=auto``), so a trimmed clip of those conversions keeps it
and the performer still drops a pose rather than the first captured frame.

Run: ``.venv/bin/python -m lucy_live.tools.trim_bvh IN OUT --first N --last M
[--step 2] [--keep-first]``; it prints the sha256 of both files and the rows kept.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path

FORM = "IN OUT --first N --last M [--step K] [--keep-first]"


class TrimError(ValueError):
    """A BVH text or a frame range the tool cannot cut; names the file, line and form."""


@dataclass(frozen=True)
class MotionSection:
    """Where the numbers and rows of a BVH text's ``MOTION`` section are.

    ``lines`` are the text's lines, each with its own line end (LF or CRLF: a file may
    mix them); ``frames_line`` and ``time_line`` index the ``Frames:`` and
    ``Frame Time:`` lines, ``rows`` the motion rows (blank lines at the end excluded);
    ``frame_time_s`` is seconds per row.
    """

    lines: list[str]
    frames_line: int
    time_line: int
    rows: range
    frame_time_s: float


def _number_after(line: str, label: str, path: str, line_no: int) -> re.Match:
    match = re.fullmatch(rf"(\s*{label}\s*)([-+0-9.eE]+)(\s*)", line)
    if match is None:
        raise TrimError(f"{path}:{line_no + 1}: expected '{label} <number>', got {line.strip()!r}")
    return match


def read_motion(text: str, path: str = "<bvh>") -> MotionSection:
    """The ``MOTION`` section of a BVH text.

    Raises :class:`TrimError` naming ``path`` and the line when the section, its
    ``Frames:`` or ``Frame Time:`` line is missing, or the rows do not number ``Frames``.
    """
    lines = text.splitlines(keepends=True)
    try:
        motion = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    except StopIteration:
        raise TrimError(f"{path}: no 'MOTION' line: not a BVH file") from None
    if motion + 2 >= len(lines):
        raise TrimError(
            f"{path}:{motion + 1}: 'MOTION' must be followed by 'Frames:' and 'Frame Time:'"
        )
    frames_text = _number_after(lines[motion + 1], "Frames:", path, motion + 1).group(2)
    time_text = _number_after(lines[motion + 2], "Frame Time:", path, motion + 2).group(2)
    frames, frame_time = int(float(frames_text)), float(time_text)
    end = len(lines)
    while end > motion + 3 and not lines[end - 1].strip():
        end -= 1
    rows = range(motion + 3, end)
    if len(rows) != frames:
        raise TrimError(
            f"{path}:{motion + 2}: 'Frames: {frames}' but the file has {len(rows)} motion rows"
        )
    if not frame_time > 0:
        raise TrimError(
            f"{path}:{motion + 3}: 'Frame Time:' must be positive seconds, got {frame_time}"
        )
    return MotionSection(lines, motion + 1, motion + 2, rows, frame_time)


def _replace_number(line: str, label: str, value: str, path: str, line_no: int) -> str:
    """``line`` (its line end kept) with the number after ``label`` replaced."""
    match = _number_after(line, label, path, line_no)
    return line[: match.start(2)] + value + line[match.end(2) :]


def _scaled_time(line: str, step: int, path: str, line_no: int) -> str:
    """The ``Frame Time:`` line with its seconds times ``step``, same decimals and style."""
    text = _number_after(line, "Frame Time:", path, line_no).group(2)
    decimals = len(text.split(".")[1]) if "." in text else 0
    value = f"{float(text) * step:.{decimals}f}"
    if text.startswith(".") and value.startswith("0."):
        value = value[1:]  # ".0083333" stays in the conversion's own style
    return _replace_number(line, "Frame Time:", value, path, line_no)


def trim_bvh(
    text: str,
    first: int,
    last: int,
    *,
    step: int = 1,
    keep_first: bool = False,
    path: str = "<bvh>",
) -> str:
    """``text`` with only motion rows ``first`` to ``last`` (inclusive, 0-based; every
    ``step``-th from ``first``), row 0 ahead of them when ``keep_first``.

    ``Frames:`` becomes the number of rows kept and ``Frame Time:`` (seconds) is
    multiplied by ``step``; every other line is kept as it is, its line end included.
    Raises :class:`TrimError` naming ``path`` for a malformed file or a range outside
    its rows.
    """
    section = read_motion(text, path)
    count = len(section.rows)
    if step < 1:
        raise TrimError(f"{path}: step must be a whole number of rows >= 1, got {step} ({FORM})")
    lowest = 1 if keep_first else 0
    if not lowest <= first <= last < count:
        why = " (row 0 is kept by --keep-first, so the range starts at 1)" if keep_first else ""
        raise TrimError(
            f"{path}: rows {first}..{last} are not inside the file's rows "
            f"{lowest}..{count - 1}{why} ({FORM})"
        )
    chosen = list(range(first, last + 1, step))
    if keep_first:
        chosen = [0, *chosen]
    lines, start = section.lines, section.rows.start
    head = [
        *lines[: section.frames_line],
        _replace_number(
            lines[section.frames_line], "Frames:", str(len(chosen)), path, section.frames_line
        ),
        _scaled_time(lines[section.time_line], step, path, section.time_line),
    ]
    rows = [lines[start + row] for row in chosen]
    ending = "\r\n" if rows[0].endswith("\r\n") else "\n"
    rows = [row if row.endswith(("\n", "\r")) else row + ending for row in rows[:-1]] + rows[-1:]
    return "".join(head + rows)


def sha256(data: bytes) -> str:
    """The sha256 of ``data`` as 64 hex digits."""
    return hashlib.sha256(data).hexdigest()


def main(argv: list[str] | None = None) -> int:
    """The command line (see the module docstring); 0 on success, 2 on a bad cut."""
    parser = argparse.ArgumentParser(prog="trim_bvh", description=__doc__.splitlines()[0])
    parser.add_argument("input", type=Path)
    parser.add_argument("output", type=Path)
    parser.add_argument("--first", type=int, required=True, help="first motion row kept (0-based)")
    parser.add_argument("--last", type=int, required=True, help="last motion row kept (inclusive)")
    parser.add_argument("--step", type=int, default=1, help="keep every K-th row (2: 120 to 60 Hz)")
    parser.add_argument("--keep-first", action="store_true", help="also keep row 0 (T-pose)")
    args = parser.parse_args(argv)
    data = args.input.read_bytes()
    try:
        text = data.decode("utf-8")
        out = trim_bvh(
            text,
            args.first,
            args.last,
            step=args.step,
            keep_first=args.keep_first,
            path=str(args.input),
        )
    except (TrimError, UnicodeDecodeError) as err:
        print(f"trim_bvh: {err}", file=sys.stderr)
        return 2
    result = out.encode("utf-8")
    args.output.write_bytes(result)
    rows = len(read_motion(out, str(args.output)).rows)
    print(f"{args.input}: sha256 {sha256(data)} ({len(data)} bytes)")
    print(f"{args.output}: sha256 {sha256(result)} ({len(result)} bytes, {rows} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
