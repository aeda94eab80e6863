"""Text from outside (the network, a device, a file name) made safe to print.

A terminal obeys escape sequences: bytes a sender chose must never reach one raw. Every
control character (C0, DEL, C1) is written as an escape; the rest is kept as it is.
"""

from __future__ import annotations

import re

_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def printable(text: object, limit: int | None = None) -> str:
    """``str(text)`` with control characters escaped (``\\x1b``), cut to ``limit``."""
    value = str(text)
    if limit is not None and len(value) > limit:
        value = value[:limit] + "..."
    return _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), value)
