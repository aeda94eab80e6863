"""The render nodes' status datagrams, read side by side (``lucy nodes``): no ``bpy``.

Each render node sends its figures twice a second as one JSON datagram (format
``lucy-live.render-node-status``, version 1: :mod:`..blender.render_node`). A
:class:`NodeStatusBoard` keeps the newest datagram of each node (by name and address),
counts datagrams that are not node status (``malformed``, with the last reason), and
:func:`format_board` lays the nodes out as one table, a row per node.
"""

from __future__ import annotations

import json
import socket
import struct
import time
from dataclasses import dataclass, field
from typing import Final

NODE_STATUS_FORMAT: Final = "lucy-live.render-node-status"
NODE_STATUS_VERSION: Final = 1
COLUMNS: Final = (
    ("node", 14),
    ("timecode", 12),
    ("due", 6),
    ("rendered", 8),
    ("skipped", 7),
    ("render ms", 9),
    ("latency ms", 10),
    ("lost", 5),
    ("outputs", 24),
)


@dataclass
class NodeStatusBoard:
    """The newest status of every node heard from, keyed by (name, "host:port")."""

    nodes: dict[tuple[str, str], dict] = field(default_factory=dict)
    malformed: int = 0
    last_reason: str = ""

    def take(self, datagram: bytes, sender: tuple[str, int]) -> bool:
        """Keep ``datagram`` if it is a node's status; else count it. Returns whether kept."""
        try:
            status = json.loads(datagram.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            return self._refuse(f"{sender[0]}:{sender[1]}: not JSON ({error})")
        if not isinstance(status, dict) or status.get("format") != NODE_STATUS_FORMAT:
            return self._refuse(f"{sender[0]}:{sender[1]}: format is not {NODE_STATUS_FORMAT!r}")
        if status.get("version") != NODE_STATUS_VERSION:
            return self._refuse(
                f"{sender[0]}:{sender[1]}: version {status.get('version')!r}, expected "
                f"{NODE_STATUS_VERSION}"
            )
        if not isinstance(status.get("node"), str):
            return self._refuse(f"{sender[0]}:{sender[1]}: field 'node' is not a string")
        self.nodes[(status["node"], f"{sender[0]}:{sender[1]}")] = status
        return True

    def _refuse(self, reason: str) -> bool:
        self.malformed += 1
        self.last_reason = reason
        return False


def _cell(status: dict, column: str) -> str:
    def ms(stage: dict | None) -> str:
        value = (stage or {}).get("median")
        return "-" if value is None else f"{value:.0f}"

    if column == "node":
        return status["node"]
    if column == "timecode":
        return str(status.get("last_timecode") or "-")
    if column in ("due", "rendered", "skipped", "lost"):
        key = {"lost": "frames_lost"}.get(column, f"frames_{column}")
        return str(status.get(key, "-"))
    if column == "render ms":
        return ms((status.get("stages_ms") or {}).get("render"))
    if column == "latency ms":
        return ms(status.get("latency_ms"))
    outputs = status.get("outputs") or {}
    failed = [name for name, state in outputs.items() if state != "ok"]
    return ", ".join(f"{name} STOPPED" for name in failed) or (", ".join(outputs) or "none")


def format_board(board: NodeStatusBoard) -> str:
    """The nodes side by side: a header and one row per node, sorted by name."""
    header = "  ".join(name.ljust(width) for name, width in COLUMNS).rstrip()
    rows = [header]
    for (_name, _address), status in sorted(board.nodes.items()):
        cells = [_cell(status, name).ljust(width) for name, width in COLUMNS]
        rows.append("  ".join(cells).rstrip())
    if not board.nodes:
        rows.append("(no render node heard from)")
    if board.malformed:
        rows.append(f"{board.malformed} datagram(s) not node status; last: {board.last_reason}")
    return "\n".join(rows)


def listen(
    port: int, group: str | None = None, address: str = "", seconds: float = 2.0
) -> NodeStatusBoard:
    """Listen on ``port`` (joining multicast ``group`` when given) for ``seconds`` and
    return what was heard. Raises ``OSError`` naming the port when it cannot be bound."""
    board = NodeStatusBoard()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((group or address, port))
        except OSError as error:
            where = f"{group or address}:{port}"
            raise OSError(f"cannot listen for node status on {where}: {error}") from error
        if group is not None:
            membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            sock.settimeout(left)
            try:
                datagram, sender = sock.recvfrom(65536)
            except TimeoutError:
                break
            board.take(datagram, sender)
    finally:
        sock.close()
    return board
