# URL form: <device>+udp://HOST:PORT  -- listen on HOST:PORT (0.0.0.0 for every interface,
# a multicast group to join it); vmc+udp and freed+udp pick the protocol on top.
"""UDP sockets: receivers for device datagrams and the frame publisher's sender."""

from __future__ import annotations

import errno
import ipaddress
import socket
import struct

from . import TransportError

MAX_DATAGRAM = 65535
RECEIVE_BUFFER = 1 << 20  # a burst of a second at 1 kHz without drops


def open_receiver(url_text: str, host: str, port: int, form: str, timeout_s: float = 0.1):
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        raise TransportError(
            f"{url_text}: {host!r} is not an IP address (expected {form})"
        ) from None
    family = socket.AF_INET6 if address.version == 6 else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
        if address.is_multicast and family == socket.AF_INET:
            # A multicast group is shared by design: every receiver on the machine joins.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(("", port))
            membership = struct.pack("4s4s", address.packed, socket.inet_aton("0.0.0.0"))
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
        else:
            sock.bind((host, port))
        sock.settimeout(timeout_s)
    except OSError as error:
        sock.close()
        if error.errno == errno.EADDRINUSE:
            # Unicast ports are bound exclusively (no SO_REUSEADDR): another program
            # bound to it would otherwise share, or take, the device's datagrams.
            raise TransportError(
                f"{url_text}: cannot listen on {host}:{port}: the port is taken by another "
                "program (the bridge binds it exclusively: stop that program or choose "
                f"another port; expected {form})"
            ) from None
        raise TransportError(
            f"{url_text}: cannot listen on {host}:{port}: {error.strerror} (expected {form})"
        ) from None
    return sock


def open_sender(host: str, port: int, *, ttl: int = 1) -> socket.socket:
    address = ipaddress.ip_address(host)
    family = socket.AF_INET6 if address.version == 6 else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    if address.is_multicast and family == socket.AF_INET:
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    return sock
