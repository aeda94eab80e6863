"""The render nodes' status side by side (addon/program/node_status.py, `lucy nodes`), on
real sockets: each node's newest datagram kept, anything else counted with its reason."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time

from lucy_live.addon.program.node_status import NodeStatusBoard, format_board, listen

from ...ports import free_udp_port

LUCY_NODES = (sys.executable, "-m", "lucy_live.addon.cli", "nodes", "--listen")


def _status(node: str, due: int, rendered: int, **extra) -> bytes:
    message = {
        "format": "lucy-live.render-node-status",
        "version": 1,
        "node": node,
        "frames_due": due,
        "frames_rendered": rendered,
        "frames_skipped": due - rendered,
        "last_timecode": "10:00:01:00",
        "stages_ms": {"render": {"median": 81.4}},
        "latency_ms": {"median": 212.0},
        "frames_lost": 0,
        "outputs": {"frames": "ok", "video": "ok"},
    }
    message.update(extra)
    return json.dumps(message).encode()


def test_the_newest_status_of_each_node_is_kept_and_garbage_counted():
    board = NodeStatusBoard()
    sender = ("127.0.0.1", 50000)
    assert board.take(_status("program", 10, 8), sender)
    assert board.take(_status("program", 20, 15), sender)
    assert board.take(_status("preview", 20, 5, outputs={"ndi": "OSError: gone"}), sender)
    assert not board.take(b"\xff\xfe", sender)
    assert not board.take(b'{"format": "lucy-live.bridge-status"}', sender)
    assert not board.take(_status("x", 1, 1, version=2), sender)
    assert board.malformed == 3 and "version 2, expected 1" in board.last_reason
    table = format_board(board).splitlines()
    assert table[0].split()[:5] == ["node", "timecode", "due", "rendered", "skipped"]
    assert table[1].split()[:5] == ["preview", "10:00:01:00", "20", "5", "15"]
    assert table[2].split()[:5] == ["program", "10:00:01:00", "20", "15", "5"]
    assert "ndi STOPPED" in table[1]
    assert "3 datagram(s) not node status" in table[-1]


def test_listen_hears_nodes_on_a_real_socket_and_lucy_nodes_prints_them():
    port = free_udp_port()

    def send():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            for _ in range(20):
                out.sendto(_status("program", 50, 40), ("127.0.0.1", port))
                out.sendto(_status("preview", 50, 25), ("127.0.0.1", port))
                time.sleep(0.05)

    thread = threading.Thread(target=send)
    thread.start()
    board = listen(port, address="127.0.0.1", seconds=0.5)
    thread.join()
    assert {name for name, _ in board.nodes} == {"program", "preview"}
    thread = threading.Thread(target=send)
    command = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.addon.cli",
            "nodes",
            "--listen",
            f"udp://127.0.0.1:{port}",
            "--seconds",
            "1.5",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(0.5)  # it binds before the nodes speak
    thread.start()
    out, err = command.communicate(timeout=60)
    thread.join()
    assert command.returncode == 0, err
    assert "program" in out and "preview" in out and "rendered" in out.splitlines()[0]


def test_lucy_nodes_with_no_node_or_a_bad_url_says_so():
    quiet = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.addon.cli",
            "nodes",
            "--listen",
            f"udp://127.0.0.1:{free_udp_port()}",
            "--seconds",
            "0.2",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert quiet.returncode == 1 and "no render node heard from" in quiet.stdout
    bad = subprocess.run(
        [*LUCY_NODES, "tcp://x:1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "not udp" in bad.stderr
