"""`lucy live --summary` tells what the Live panel tells: the on-air state, every device's
health and capture -> shown (median and p95, per second over the run); a bridge that
dies mid-run ends in "no signal", not "live"."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

from ...conftest import run_lucy
from ...ports import free_udp_port

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _bridge(tmp_path, port: int, *extra: str) -> subprocess.Popen:
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config), *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _live(built_rig_file, tmp_path, port: int, seconds: float) -> dict:
    summary = tmp_path / "live.json"
    result = run_lucy(
        "live",
        "--source",
        f"udp://127.0.0.1:{port}",
        "--rig",
        str(built_rig_file),
        "--seconds",
        str(seconds),
        "--summary",
        str(summary),
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    data = json.loads(summary.read_text())
    assert f"on_air {data['on_air']}" in result.stdout + result.stderr  # the one line too
    return data


def test_the_summary_carries_the_on_air_state_devices_and_capture_to_shown(
    built_rig_file, tmp_path
):
    port = free_udp_port(pair=True)
    bridge = _bridge(tmp_path, port)
    try:
        data = _live(built_rig_file, tmp_path, port, 4)
    finally:
        bridge.terminate()
        bridge.communicate(timeout=60)
    assert data["on_air"] == "live", data["on_air_line"]
    devices = {d["device"]: d for d in data["devices"]}
    assert devices["body points"]["text"] == "body points: 7 live, 0 stale, 0 lost"
    assert devices["camera"]["state"] == "ok"
    assert devices["bridge performer"]["state"] == "ok"
    latency = data["capture_to_shown_ms"]
    # Locked to the bridge's 60 Hz clock, the default body delay of 2 frames is 33 ms,
    # plus the tick: far more than the network's send -> arrival.
    assert 30 <= latency["median"] <= 120, latency
    assert latency["median"] <= latency["p95"]
    assert latency["shown"] > 10
    per_second = [row for row in data["capture_to_shown_ms_per_s"] if row[0] is not None]
    assert per_second and all(30 <= median <= 150 for median, _p95 in per_second), per_second


def _wait_until_bound(port: int, process: subprocess.Popen, seconds: float = 120) -> None:
    """Until something holds 127.0.0.1:``port`` (``lucy live`` listening)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and process.poll() is None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                return
        time.sleep(0.05)
    pytest.fail(f"lucy live never listened on {port}")


def test_a_bridge_that_dies_mid_run_ends_the_summary_in_no_signal(built_rig_file, tmp_path):
    port = free_udp_port(pair=True)
    summary = tmp_path / "live.json"
    command = ["live", "--source", f"udp://127.0.0.1:{port}", "--rig", str(built_rig_file)]
    options = ["--seconds", "8", "--summary", str(summary)]
    live = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.addon.cli", *command, *options],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    bridge = None
    try:
        _wait_until_bound(port, live)
        bridge = _bridge(tmp_path, port, "--seconds", "3")  # dies 5 s before the end
        out, _ = live.communicate(timeout=300)
    finally:
        live.kill()
        if bridge is not None:
            bridge.kill()
            bridge.communicate(timeout=60)
    assert live.returncode == 0, out[-3000:]
    data = json.loads(summary.read_text())
    assert data["applied"] > 0, data["on_air_line"]
    assert data["on_air"] == "no signal", data["on_air_line"]
    assert data["on_air_line"].startswith("no signal for "), data["on_air_line"]
    assert "the last pose" in data["on_air_line"]
    assert data["capture_to_shown_ms"]["shown"] == 0  # nothing shown in the last second
    assert "on_air no signal" in out
