"""Blender's deprecation warnings in a Blender-side run, held to a known list per version.

A Blender release deprecates before it removes: what warns in 5.3 is what breaks in the
next. Every deprecation a Blender-side run meets is collected, two ways:

- Python warnings (``DeprecationWarning``, ``PendingDeprecationWarning``,
  ``FutureWarning``) raised while a test runs or is collected: pytest records them (its
  default filter shows these categories for every module), ``pytest_warning_recorded``
  passes them here with where they came from;
- lines Blender prints itself (its C code writes to stdout/stderr, which pytest captures
  per test): every captured line that says "deprecat".

Each is normalised (addresses, line numbers of Blender's own scripts and runs of spaces
taken out) and compared, at the end of the run, with ``tests/blender_deprecations/
<major.minor>.txt`` of the running Blender (one warning a line; ``#`` comments). A
warning not on the list fails the run, printed with its text and the test and place it
came from; a listed one no longer seen is reported, not failed (a test may have moved).
``LUCY_DEPRECATIONS=write`` writes the list of this run instead (for a new Blender, after
reading every line it holds). Output of the ``lucy`` subprocesses the tests start is
those tests' own to check.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

KNOWN_DIR = Path(__file__).resolve().parent / "blender_deprecations"
CATEGORIES = ("DeprecationWarning", "PendingDeprecationWarning", "FutureWarning")
_ADDRESS = re.compile(r"0x[0-9a-fA-F]+")
_SPACES = re.compile(r"\s+")
_TIMESTAMP = re.compile(r"^\d\d:\d\d\.\d+\s+")  # Blender's log prefix, 00:00.532


def normalise(text: str) -> str:
    """One warning as a line of the known list."""
    text = _TIMESTAMP.sub("", text.strip())
    return _SPACES.sub(" ", _ADDRESS.sub("0x…", text)).strip()


@dataclass
class Collected:
    """The deprecations a run met: normalised text -> the first (test, place) seen."""

    seen: dict[str, tuple[str, str]] = field(default_factory=dict)

    def warning(self, category: str, message: str, nodeid: str, place: str) -> None:
        if category in CATEGORIES:
            self.seen.setdefault(normalise(f"{category}: {message}"), (nodeid or "-", place))

    def printed(self, text: str, nodeid: str, stream: str) -> None:
        for line in text.splitlines():
            if "deprecat" in line.lower():
                self.seen.setdefault(normalise(line), (nodeid, f"captured {stream}"))


def known_path(version: tuple[int, ...]) -> Path:
    return KNOWN_DIR / f"{version[0]}.{version[1]}.txt"


def read_known(path: Path) -> set[str]:
    if not path.is_file():
        return set()
    lines = path.read_text(encoding="utf-8").splitlines()
    return {normalise(line) for line in lines if line.strip() and not line.startswith("#")}


def write_known(path: Path, collected: Collected, version_string: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (
        f"# Deprecation warnings of Blender {version_string} met by `pytest -m blender`"
        " (tests/blender_deprecations.py);\n# one a line. A warning not listed here fails"
        " the run.\n"
    )
    path.write_text(header + "".join(f"{w}\n" for w in sorted(collected.seen)), "utf-8")


def judge(
    collected: Collected, version: tuple[int, ...], version_string: str
) -> tuple[bool, list[str]]:
    """(whether the run fails: a warning not on the list, the lines to print at its end)."""
    path = known_path(version)
    if os.environ.get("LUCY_DEPRECATIONS") == "write":
        write_known(path, collected, version_string)
        count = len(collected.seen)
        return False, [f"Blender {version_string}: {count} deprecation(s) written to {path}"]
    known = read_known(path)
    new = {w: where for w, where in collected.seen.items() if w not in known}
    gone = sorted(known - set(collected.seen))
    lines = []
    if new:
        lines.append(
            f"NEW Blender {version_string} deprecation warning(s), not in {path.name} "
            f"({path}): fix the code, or list them there"
        )
        lines += [f"  {w}\n      from {test} ({place})" for w, (test, place) in sorted(new.items())]
    lines.append(
        f"Blender {version_string}: {len(collected.seen)} deprecation warning(s) met, "
        f"{len(known)} known ({path.name})"
    )
    lines += [f"  listed, not seen this run: {w}" for w in gone]
    return bool(new), lines
