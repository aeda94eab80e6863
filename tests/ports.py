"""A free UDP port on loopback for a test's bridge or receiver (no project import, so
both test sides use it), and the embedded emulated studio on private links and ports."""

from __future__ import annotations

import socket
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EMULATED_STUDIO = REPO / "bridge" / "studios" / "emulated.toml"


def free_udp_port(pair: bool = False) -> int:
    """A port nothing on 127.0.0.1 holds now (the OS's pick; free again at once). With
    ``pair``, the next port is free too (a bridge's stream port and its status port)."""
    while True:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
            if not pair:
                return port
            if port >= 65534:
                continue
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as status:
                try:
                    status.bind(("127.0.0.1", port + 1))
                except OSError:
                    continue
            return port


def private_emulated_studio(folder: Path) -> Path:
    """The embedded emulated studio (``bridge/studios/emulated.toml``) rewritten so its pty
    links sit in ``folder`` and its camera, stream and status ports are free ones; returns
    the new config's path.

    Another bridge on this machine (a demo, another test run, one a crash left behind)
    may hold ``/tmp/lucy-live`` and the default ports, and a bridge neither replaces a
    link it did not make nor shares a UDP port: a test on the defaults fails for reasons
    that are not its own."""
    studio = EMULATED_STUDIO.read_text()
    for default in ("/tmp/lucy-live/", "127.0.0.1:40000", "port = 47474"):
        if default not in studio:
            raise AssertionError(f"{EMULATED_STUDIO}: no {default!r} to make private")
    studio = studio.replace("/tmp/lucy-live/", f"{folder}/pty-")
    studio = studio.replace("127.0.0.1:40000", f"127.0.0.1:{free_udp_port()}")
    studio = studio.replace("port = 47474", f"port = {free_udp_port(pair=True)}")
    config = folder / "emulated.toml"
    config.write_text(studio)
    return config


def multicast_unavailable(group: str) -> str | None:
    """Why this machine cannot join the multicast ``group`` (the OS's error), or None."""
    import struct

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
        probe.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    except OSError as error:
        return str(error)
    finally:
        probe.close()
    return None


def sim_studio(
    folder: Path,
    address: str,
    port: int,
    rate: str = "25",
    camera: str = "sim://camera?seed=1&tilt=-11.5&pan=4",
) -> Path:
    """A studio config of a virtual performer (calisthenics, 1.70 m) and a virtual camera
    sending to ``address:port``, with free-run timecode from 10:00:00:00 at ``rate``;
    returns its path (``folder/studio.toml``)."""
    config = folder / "studio.toml"
    config.write_text(
        f'[output]\naddress = "{address}"\nport = {port}\n'
        f'[timecode]\nrate = "{rate}"\nsource = "free-run"\nstart = "10:00:00:00"\n'
        '[[device]]\nname = "performer"\nurl = "sim://calisthenics?height=1.70&seed=1"\n'
        f'[[device]]\nname = "camera"\nurl = "{camera}"\n'
    )
    return config


def listening_monitor():
    """A ``lucy-bridge monitor`` (``bridge.monitor.Monitor``) bound on 127.0.0.1 to a free
    port and the one after it (frames, status), retried while another process takes one
    between the check and the bind. Returns (monitor, port); the caller closes it."""
    from lucy_live.bridge.monitor import Monitor

    while True:
        port = free_udp_port(pair=True)
        try:
            return Monitor("127.0.0.1", port), port
        except OSError:
            continue
