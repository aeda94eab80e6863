"""The one way the bake, the commands and the live session's bake report to their caller.

``report(level, message)``: ``level`` is ``"INFO"``, ``"WARNING"`` or ``"ERROR"`` (an
operator's ``self.report`` levels), ``message`` one line for the person at the console
or the status bar.
"""

from __future__ import annotations

from collections.abc import Callable

Report = Callable[[str, str], None]


def print_report(level: str, message: str) -> None:
    """The default :data:`Report`: one line on standard output (the ``lucy`` command)."""
    print(f"{level}: {message}")
