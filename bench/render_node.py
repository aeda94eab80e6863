"""Render nodes on this machine, the product path: the real bridge streams to a multicast
group, ``lucy render-node`` processes render it, ``lucy live`` (the operator's session)
ticks beside them.

Each scenario starts its Blender processes, waits until every one listens (its pose log
exists), then runs the bridge (the virtual performer and camera in real time, 25 fps
timecode, free run) for ``--seconds``. Per node: frames due, rendered and skipped while
the stream ran (due = rendered + skipped, checked), rendered frames per second of stream
(each written as a PNG named by timecode, `--out`: the output stage),
the stage costs (median ms) and capture-to-output latency. Per operator session: studio
frames shown, skipped and late per second of stream, against 25.

Scenarios: one node alone at 480x270, 960x540 and 1920x1080 (Workbench), one EEVEE node
at 480x270; the operator alone, with one node and with two nodes (Workbench 480x270).

    .venv/bin/python bench/render_node.py [--seconds 20]

Results go to ``docs/bench-render-node.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GROUP = "239.255.76.93"
PERFORMER = "sim://calisthenics?height=1.70&seed=1"
RATE = 25
BRIDGE = (sys.executable, "-m", "lucy_live.bridge")


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _lucy(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.addon.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _scenario(
    name: str, rig: Path, folder: Path, seconds: float, nodes: list[dict], operator: bool
) -> dict:
    """Run one scenario; returns its figures."""
    port = _free_port()
    folder.mkdir(parents=True)
    config = folder / "studio.toml"
    config.write_text(
        f'[output]\naddress = "{GROUP}"\nport = {port}\n'
        f'[timecode]\nrate = "{RATE}"\nsource = "free-run"\nstart = "10:00:00:00"\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1&tilt=-11.5&pan=4"\n'
    )
    source = f"udp://{GROUP}:{port}"
    listen_s = seconds + 90  # boot, the stream, and room to spare
    processes: dict[str, tuple[subprocess.Popen, Path, Path]] = {}
    for index, node in enumerate(nodes):
        label = f"node-{index}"
        summary, log = folder / f"{label}.json", folder / f"{label}.npz"
        processes[label] = (
            _lucy(
                "render-node", "--source", source, "--rig", str(rig),
                "--engine", node["engine"], "--resolution", node["resolution"],
                "--seconds", str(listen_s), "--summary", str(summary),
                "--pose-log", str(log), "--name", label,
                "--out", str(folder / f"{label}-frames"),
            ),
            summary,
            log,
        )  # fmt: skip
    if operator:
        summary, log = folder / "operator.json", folder / "operator.npz"
        processes["operator"] = (
            _lucy(
                "live", "--source", source, "--rig", str(rig), "--seconds", str(listen_s),
                "--summary", str(summary), "--pose-log", str(log),
            ),
            summary,
            log,
        )  # fmt: skip
    deadline = time.monotonic() + 180
    while not all(log.exists() for _, _, log in processes.values()):
        for label, (process, _, _) in processes.items():
            if process.poll() is not None:
                raise SystemExit(f"{name}: {label} exited: {process.communicate()[1][-2000:]}")
        if time.monotonic() > deadline:
            raise SystemExit(f"{name}: the Blender processes did not start")
        time.sleep(0.2)
    bridge = subprocess.run(
        [*BRIDGE, "run", "--config", str(config), "--seconds", str(seconds)],
        capture_output=True,
        text=True,
        timeout=seconds + 120,
        cwd=tempfile.gettempdir(),
    )
    if bridge.returncode != 0:
        raise SystemExit(f"{name}: the bridge failed: {bridge.stderr[-2000:]}")
    for process, _, _ in processes.values():  # they stop by themselves; no need to wait
        process.terminate()  # out their listening time: SIGTERM ends bpy's loop
    figures = {"name": name, "seconds": seconds}
    for label, (process, summary, _) in processes.items():
        try:
            process.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
        if not summary.exists():
            raise SystemExit(f"{name}: {label} wrote no summary (exit {process.returncode})")
        figures[label] = json.loads(summary.read_text())
    return figures


def _node_row(name: str, node: dict, seconds: float) -> str:
    stages = node["stages_ms"]
    due, rendered, skipped = node["frames_due"], node["frames_rendered"], node["frames_skipped"]
    assert due == rendered + skipped, node
    cells = [
        name,
        str(due),
        str(rendered),
        str(skipped),
        f"{rendered / seconds:.1f}",
        *(f"{stages[s]['median']:.1f}" if stages[s]["median"] is not None else "-"
          for s in ("solve", "pose_write", "depsgraph", "render", "output")),
        f"{node['latency_ms']['median']:.0f} / {node['latency_ms']['p95']:.0f}",
        str(node["frames_lost"]),
    ]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def _operator_row(name: str, live: dict, seconds: float) -> str:
    return (
        f"| {name} | {live['frames_shown']} | {live['frames_shown'] / seconds:.1f} | "
        f"{live['frames_skipped']} | {live['frames_late']} | {live['lost']} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="stream seconds a scenario")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "bench-render-node.md")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    work = Path(tempfile.mkdtemp(prefix="lucy-bench-node-"))
    rig = work / "lucy.blend"
    subprocess.run(
        [sys.executable, "-m", "lucy_live.addon.cli", "build-rig", "--out", str(rig)],
        check=True,
        capture_output=True,
    )
    small = {"engine": "workbench", "resolution": "480x270"}
    scenarios = [
        ("Workbench 480x270, alone", [small], False),
        ("Workbench 960x540, alone", [{"engine": "workbench", "resolution": "960x540"}], False),
        ("Workbench 1920x1080, alone", [{"engine": "workbench", "resolution": "1920x1080"}], False),
        ("EEVEE 480x270, alone", [{"engine": "eevee", "resolution": "480x270"}], False),
        ("operator alone", [], True),
        ("operator + 1 node (Workbench 480x270)", [small], True),
        ("operator + 2 nodes (Workbench 480x270)", [small, small], True),
    ]
    results = []
    for index, (name, nodes, operator) in enumerate(scenarios):
        print(f"{name} ...", flush=True)
        results.append(_scenario(name, rig, work / f"s{index}", args.seconds, nodes, operator))
    node_rows, operator_rows = [], []
    for result in results:
        for label, figures in result.items():
            if label.startswith("node-"):
                node_rows.append(_node_row(f"{result['name']}: {label}", figures, args.seconds))
            elif label == "operator":
                operator_rows.append(_operator_row(result["name"], figures, args.seconds))
    import bpy  # the version, for the record

    lines = [
        "# Bench: render nodes",
        "",
        f"`bench/render_node.py --seconds {args.seconds:g}`, {time.strftime('%Y-%m-%d')}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"bpy {bpy.app.version_string}, no GPU (Workbench and EEVEE on the CPU). The real "
        f"bridge streams a virtual performer and camera at {RATE} fps timecode to a "
        "multicast group for each scenario; `lucy render-node` and `lucy live` processes "
        "(each its own Blender) receive it. Frames are counted while the stream ran.",
        "",
        "## Render nodes",
        "",
        "Due = rendered + skipped (the node renders the newest due frame after a slow one).",
        "fps: frames rendered per second of stream. Stage medians in ms; latency "
        "capture-to-output median / p95 ms.",
        "",
        "| scenario | due | rendered | skipped | fps | solve | pose write | depsgraph "
        "| render | output | latency | lost |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        *node_rows,
        "",
        f"## The operator's session (goal: {RATE} studio frames shown a second)",
        "",
        "| scenario | frames shown | shown/s | skipped | late | lost |",
        "|---|---|---|---|---|---|",
        *operator_rows,
        "",
    ]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
