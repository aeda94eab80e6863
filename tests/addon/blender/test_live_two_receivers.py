"""Two render nodes on one multicast group show the same pose for the same timecode.

Two ``lucy live`` processes (separate Blenders, each its own monotonic clock as far as
the frames are concerned: they find frames by studio time) join the studio's multicast
group before the bridge starts; each logs every studio frame it shows. For every frame
both showed, Lucy's joint positions must be bit-identical.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from ...ports import free_udp_port, multicast_unavailable

pytestmark = pytest.mark.blender

GROUP = "239.255.76.91"
PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _lucy_live(rig, port: int, log, summary, seconds: float) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lucy_live.addon.cli",
            "live",
            "--source",
            f"udp://{GROUP}:{port}",
            "--rig",
            str(rig),
            "--seconds",
            str(seconds),
            "--pose-log",
            str(log),
            "--summary",
            str(summary),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_two_receivers_show_bit_identical_poses_for_every_timecode_both_showed(
    built_rig_file, tmp_path
):
    why = multicast_unavailable(GROUP)
    if why is not None:
        pytest.skip(f"this machine cannot join multicast groups: {why}")
    port = free_udp_port()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "{GROUP}"\nport = {port}\n'
        '[timecode]\nrate = "25"\nsource = "free-run"\nstart = "10:00:00:00"\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    logs = [tmp_path / "node-a.npz", tmp_path / "node-b.npz"]
    summaries = [tmp_path / "node-a.json", tmp_path / "node-b.json"]
    nodes = [
        _lucy_live(built_rig_file, port, log, summary, 35)
        for log, summary in zip(logs, summaries, strict=True)
    ]
    bridge = None
    try:
        deadline = time.monotonic() + 120
        while not all(log.exists() for log in logs):  # both listen before the first frame
            assert all(n.poll() is None for n in nodes), [n.communicate() for n in nodes]
            assert time.monotonic() < deadline, "the live sessions did not start"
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
                # 250 studio frames: on a loaded machine each node shows a fraction of
                # them, and at least 50 must be shown by both for the check to mean much.
                "10",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert bridge.returncode == 0, bridge.stderr
    finally:
        # Each session listens 35 s from its start, then writes its summary and its log.
        outputs = [node.communicate(timeout=180) for node in nodes]
    for node, (out, err) in zip(nodes, outputs, strict=True):
        assert node.returncode == 0 and summaries[0].exists() and summaries[1].exists(), (out, err)
    shown = []
    for log, summary in zip(logs, summaries, strict=True):
        data = np.load(log)
        result = json.loads(summary.read_text())
        assert result["locked"] and result["timecode_rate"] == "25", result
        assert result["last_error"] == "", result
        on_time = ~data["late"]  # a late frame shows the newest frame instead: not compared
        assert on_time.sum() >= 50, f"{log.name}: {int((~on_time).sum())} frames late"
        frames, heads = data["frames"][on_time], data["bone_heads"][on_time]
        shown.append({int(f): h for f, h in zip(frames, heads, strict=True)})
    common = sorted(set(shown[0]) & set(shown[1]))
    assert len(common) >= 50, (len(shown[0]), len(shown[1]), len(common))
    assert not np.array_equal(shown[0][common[0]], shown[0][common[-1]])  # Lucy moved
    different = [f for f in common if not np.array_equal(shown[0][f], shown[1][f])]
    assert different == [], (
        f"{len(different)} of {len(common)} frames differ, first {different[:3]}"
    )
