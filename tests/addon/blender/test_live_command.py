"""`lucy live` headless: the real bridge streams UDP, the command ticks, records and writes
its summary with latency over the whole run. (It renders nothing: `lucy render-node` does,
tests/addon/test_render_node_command.py.)"""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import pytest

from ...conftest import run_lucy

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_lucy_live_records_and_summarises(built_rig_file, tmp_path):
    port = _free_udp_port()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1&tilt=-11.5&pan=4"\n'
    )
    bridge = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    summary = tmp_path / "live.json"
    try:
        result = run_lucy(
            "live",
            "--source",
            f"udp://127.0.0.1:{port}",
            "--rig",
            str(built_rig_file),
            "--seconds",
            "4",
            "--record",
            str(tmp_path / "live.take"),
            "--summary",
            str(summary),
            timeout=300,
        )
    finally:
        bridge.terminate()
        bridge.communicate(timeout=60)
    assert result.returncode == 0, result.stderr[-3000:]
    live = json.loads(summary.read_text())
    assert live["last_error"] == ""
    assert live["received"] > 100 and live["malformed"] == 0 and live["restarts"] == 0
    assert live["applied"] >= 30 and "rendered" not in live
    # The bridge stamps timecode (30 fps, its default): the ticks locked to its frame clock.
    assert live["locked"] and live["timecode_rate"] == "30" and live["frames_shown"] >= 30
    assert live["clock_warning"] == "" and abs(live["clock_offset_ms"]) < 1000
    assert live["performer_frames"] == {"0": live["received"]} and live["unknown_performers"] == {}
    assert len(live["transit_ms_per_s"]) == len(live["frames_per_s"]) >= 1
    assert any(median is not None for median, _ in live["transit_ms_per_s"])
    assert live["recorded_frames"] > 100 and (tmp_path / "live.take").stat().st_size > 0
