"""A free UDP port on loopback for a test's bridge or receiver (no project import, so
both test sides use it)."""

from __future__ import annotations

import socket


def free_udp_port() -> int:
    """A port nothing on 127.0.0.1 holds now (the OS's pick; free again at once)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
