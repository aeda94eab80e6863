"""`lucy render-node`: headless Blenders render the real bridge's stream at the studio's
frame rate; two nodes on one multicast group render the same pose and the same picture
for the same timecode; bad input is one line and a non-zero exit."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from ..conftest import REPO, run_lucy
from ..pngread import read_png
from ..ports import free_udp_port, multicast_unavailable, sim_studio

pytestmark = pytest.mark.blender

GROUP = "239.255.76.92"
BRIDGE = (sys.executable, "-m", "lucy_live.bridge")
LUCY = (sys.executable, "-m", "lucy_live.addon.cli")


def _node(rig, source: str, folder, seconds: float, *extra: str) -> subprocess.Popen:
    folder.mkdir()
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.addon.cli",
            "render-node",
            "--source",
            source,
            "--rig",
            str(rig),
            "--resolution",
            "64x36",
            "--seconds",
            str(seconds),
            "--out",
            str(folder / "frames"),
            "--summary",
            str(folder / "summary.json"),
            "--pose-log",
            str(folder / "poses.npz"),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_two_nodes_on_one_group_render_the_same_pose_and_picture_for_each_timecode(
    built_rig_file, tmp_path
):
    why = multicast_unavailable(GROUP)
    if why is not None:
        pytest.skip(f"this machine cannot join multicast groups: {why}")
    port = free_udp_port()
    config = sim_studio(tmp_path, GROUP, port)
    folders = [tmp_path / "program", tmp_path / "preview"]
    status_port = free_udp_port()
    board = subprocess.Popen(  # the operator's view of both nodes, side by side
        [*LUCY, "nodes", "--listen", f"udp://127.0.0.1:{status_port}", "--seconds", "75"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    nodes = [
        # Every fifth frame (5 fps): the same timecodes on both nodes while each keeps up.
        _node(
            built_rig_file,
            f"udp://{GROUP}:{port}",
            folder,
            30,
            "--name",
            folder.name,
            "--every",
            "5",
            "--status-to",
            f"127.0.0.1:{status_port}",
        )
        for folder in folders
    ]
    try:
        deadline = time.monotonic() + 120
        while not all((f / "poses.npz").exists() for f in folders):  # both listen first
            assert all(n.poll() is None for n in nodes), [n.communicate() for n in nodes]
            assert time.monotonic() < deadline, "the render nodes did not start"
            time.sleep(0.2)
        bridge = subprocess.run(
            [
                sys.executable,
                "-m",
                "lucy_live.bridge",
                "run",
                "--config",
                str(config),
                "--seconds",
                "10",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert bridge.returncode == 0, bridge.stderr
    finally:
        outputs = [node.communicate(timeout=180) for node in nodes]
    figures = []
    for node, (out, err), folder in zip(nodes, outputs, folders, strict=True):
        assert node.returncode == 0, err[-3000:]
        result = json.loads((folder / "summary.json").read_text())
        figures.append(result)
        assert result["node"] == folder.name and result["timecode_rate"] == "25", result
        assert result["frames_due"] == result["frames_rendered"] + result["frames_skipped"]
        assert result["frames_rendered"] >= 2 and result["frames_lost"] == 0, result
        assert f"frames due {result['frames_due']}, rendered" in out
        files = sorted((folder / "frames").glob("*.png"))
        assert len(files) == result["frames_rendered"]
        assert not list((folder / "frames").glob("*partial*"))  # nothing half-written
    table, _err = board.communicate(timeout=120)
    rows = {line.split()[0]: line.split() for line in table.splitlines()[1:] if line.strip()}
    for result in figures:  # each node's last status is its summary's figures
        assert rows[result["node"]][2:5] == [
            str(result["frames_due"]),
            str(result["frames_rendered"]),
            str(result["frames_skipped"]),
        ], table
    pictures = [{p.stem: p for p in (f / "frames").glob("*.png")} for f in folders]
    common = sorted(set(pictures[0]) & set(pictures[1]))
    assert len(common) >= 2, (len(pictures[0]), len(pictures[1]))
    for label in common:
        program, preview = (read_png(p[label]) for p in pictures)
        assert program.shape == (36, 64, 4)
        assert np.array_equal(program, preview), f"{label}: the two nodes' pictures differ"
    poses = [np.load(f / "poses.npz") for f in folders]
    shown = [dict(zip(p["frames"].tolist(), p["bone_heads"], strict=True)) for p in poses]
    both = sorted(set(shown[0]) & set(shown[1]))
    assert len(both) >= 2
    assert all(np.array_equal(shown[0][f], shown[1][f]) for f in both)


def test_a_camera_the_rig_lacks_is_named_with_the_ones_it_has(built_rig_file, tmp_path):
    result = run_lucy(
        "render-node",
        "--source",
        f"udp://127.0.0.1:{free_udp_port()}",
        "--rig",
        str(built_rig_file),
        "--camera",
        "Wide",
        "--seconds",
        "1",
    )
    assert result.returncode != 0
    error = result.stderr.strip().splitlines()[-1]
    assert "no camera named 'Wide'" in error and "its cameras:" in error


def test_a_busy_port_is_one_line_and_a_non_zero_exit(built_rig_file):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind(("127.0.0.1", 0))
        port = holder.getsockname()[1]
        result = run_lucy(
            "render-node",
            "--source",
            f"udp://127.0.0.1:{port}",
            "--rig",
            str(built_rig_file),
            "--seconds",
            "1",
        )
    assert result.returncode != 0
    error = result.stderr.strip().splitlines()[-1]
    assert f"127.0.0.1:{port}" in error and "Traceback" not in result.stderr


def test_a_source_that_is_not_this_machines_is_one_line(built_rig_file):
    result = run_lucy(
        "render-node", "--source", "udp://192.0.2.7:47474", "--rig", str(built_rig_file)
    )
    assert result.returncode != 0
    assert "192.0.2.7:47474" in result.stderr.strip().splitlines()[-1]
    assert "Traceback" not in result.stderr


def test_ndi_carries_the_rendered_frames_with_their_timecode_and_rate(built_rig_file, tmp_path):
    """A real NDI receiver (its own process) gets the node's frames: each one's metadata
    names its timecode and rate, and its pixels are the PNG the node wrote for that
    timecode, within what NDI's compression costs (test_ndi.py measured it: RGB within
    14 levels, alpha within 4; held here to 24 and 6)."""
    pytest.importorskip("NDIlib", reason="NDI output needs the extra lucy-live[ndi]")
    config_dir = tmp_path / "ndi"
    config_dir.mkdir()
    (config_dir / "ndi-config.v1.json").write_text('{"ndi": {"networks": {"ips": "127.0.0.1"}}}')
    env = dict(os.environ, NDI_CONFIG_DIR=str(config_dir))
    name = f"lucy-node-{os.getpid()}"
    port = free_udp_port()
    config = sim_studio(tmp_path, "127.0.0.1", port)
    received = tmp_path / "received"
    received.mkdir()
    receiver = subprocess.Popen(
        [sys.executable, "-m", "tests.addon.ndi_receive", name, str(received), "4"],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    node = subprocess.Popen(
        [
            *LUCY,
            "render-node",
            "--source",
            f"udp://127.0.0.1:{port}",
            "--rig",
            str(built_rig_file),
            "--resolution",
            "64x36",
            "--seconds",
            "40",
            "--every",
            "5",
            "--out",
            str(tmp_path / "frames"),
            "--ndi",
            name,
            "--summary",
            str(tmp_path / "node.json"),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    bridge = subprocess.Popen(
        [*BRIDGE, "run", "--config", str(config), "--seconds", "25"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out, _ = receiver.communicate(timeout=180)
        assert receiver.returncode == 0, out
    finally:
        for process in (bridge, node):
            process.terminate()  # the node stops cleanly on SIGTERM and writes its summary
        _out, node_err = node.communicate(timeout=120)
        bridge.communicate(timeout=60)
    assert node.returncode == 0, node_err[-3000:]
    figures = json.loads((tmp_path / "node.json").read_text())
    assert figures["outputs"]["ndi"] == "ok", figures["outputs"]
    frames = json.loads((received / "received.json").read_text())["frames"]
    pixels = np.load(received / "received.npz")["pixels"]
    assert len(frames) >= 2
    compared = 0
    for frame, picture in zip(frames, pixels, strict=True):
        assert frame["frame_rate"] == [25, 1]
        label = re.search(r'timecode="([^"]+)"', frame["metadata"])[1]
        png = tmp_path / "frames" / (label.replace(":", "-") + ".png")
        assert png.exists(), f"NDI sent {label}, the node wrote no {png.name}"
        written = read_png(png).astype(int)
        difference = np.abs(picture.astype(int) - written)
        assert difference[..., :3].max() <= 24 and difference[..., 3].max() <= 6, label
        compared += 1
    assert compared >= 2
