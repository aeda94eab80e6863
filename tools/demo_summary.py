"""The one-screen summary at the end of `make demo` (standard library only).

Reads what the demo left in OUT: ``live.json`` (``lucy live --summary``), ``node.json``
(``lucy render-node --summary``), ``bridge.log`` (``lucy-bridge run``'s own report), the
program video, the take, the baked file and the video, and prints frames, losses, latency
and the render node's frames due, rendered and skipped.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
from pathlib import Path


def _ms(values) -> str:
    values = [v for v in values if v is not None]
    return "-" if not values else f"{statistics.median(values):.2f} ms"


def _shown(live: dict, column: int) -> str:
    """The median over the run's seconds of capture -> shown's median (column 0) or p95
    (column 1), ms, from ``lucy live --summary``'s ``capture_to_shown_ms_per_s``."""
    values = [row[column] for row in live.get("capture_to_shown_ms_per_s") or ()]
    values = [v for v in values if v is not None]
    return "-" if not values else f"{statistics.median(values):.0f}"


def _worst(values) -> str:
    values = [v for v in values if v is not None]
    return "-" if not values else f"{max(values):.2f} ms"


def _video_frames(path: Path) -> int | None:
    """Video samples in an MP4 (the first ``stsz`` box), None if unreadable."""
    data = path.read_bytes() if path.is_file() else b""
    at = data.find(b"stsz")
    return int.from_bytes(data[at + 12 : at + 16], "big") if at >= 4 else None


def _size(path: Path) -> str:
    if not path.is_file():
        return "missing"
    size = path.stat().st_size
    return f"{size / 1024:.0f} KiB" if size < 1 << 20 else f"{size / (1 << 20):.1f} MiB"


def summary(
    out: Path, seconds: float, port: int = 47474, group: str = "127.0.0.1", resolution: str = ""
) -> str:
    live = json.loads((out / "live.json").read_text())
    bridge = (out / "bridge.log").read_text() if (out / "bridge.log").is_file() else ""
    sent = re.search(r"lucy-bridge: (\d+) frames", bridge)
    devices = re.findall(r"^\s+(\w+): (\d+) records, (\d+) errors", bridge, re.MULTILINE)
    node = json.loads((out / "node.json").read_text()) if (out / "node.json").is_file() else {}
    transit = live["transit_ms_per_s"]
    build = live["build_ms_per_s"]
    rates = [r for r in live["frames_per_s"] if r]
    points = ", ".join(f"{name} {state}" for name, state in live["point_status"].items())
    width, height = (int(v) for v in resolution.split("x")) if resolution else live["resolution"]
    video = out / "demo.mp4"
    lines = [
        f"Lucy Live demo: the emulated studio on one machine, {seconds:.0f} s in all",
        f"  bridge   {sent[1] if sent else '?'} frames sent to udp://{group}:{port}; "
        + ", ".join(f"{n} {r} records {e} errors" for n, r, e in devices),
        f"  link     {live['received']} frames received in {live['seconds']:.0f} s"
        f" ({statistics.median(rates) if rates else 0:.0f}/s): {live['lost']} lost,"
        f" {live['late']} late, {live['repeated']} repeated, {live['malformed']} malformed,"
        f" {live['restarts']} restarts",
        f"  latency  send->arrival median {_ms(m for m, _ in transit)}"
        f" (p95 {_ms(p for _, p in transit)}, worst second {_worst(p for _, p in transit)});"
        f" capture->send median {_ms(m for m, _ in build)} (p95 {_ms(p for _, p in build)})",
        f"  status   {points}; camera {live['camera_status']}",
        f"  live     {live['applied']} poses applied in {live['ticks']} ticks"
        f" (the operator's session, {live['frames_shown']} studio frames shown);"
        f" on air: {live.get('on_air_line', '?')} as it ended; capture->shown median"
        f" {_shown(live, 0)} ms (p95 {_shown(live, 1)} ms), the median of its seconds",
        f"  program  render node {node.get('node', '?')}: frames due {node.get('frames_due')},"
        f" rendered {node.get('frames_rendered')}, skipped {node.get('frames_skipped')};"
        f" {node.get('first_timecode')} to {node.get('last_timecode')};"
        f" render median {(node.get('stages_ms') or {}).get('render', {}).get('median')} ms,"
        f" capture->output median {(node.get('latency_ms') or {}).get('median')} ms",
        f"           {out / 'program.mov'}: fill and key ({_size(out / 'program.mov')})",
        f"  take     {out / 'live.take'}: {live['recorded_frames']} frames"
        f" ({_size(out / 'live.take')}) -> baked {out / 'demo.blend'}",
        f"  video    {video}: {_video_frames(video)} frames {width}x{height} ({_size(video)})",
    ]
    if live.get("last_error"):
        lines.append(f"  error    {live['last_error']}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument("--seconds", type=float, default=0.0, help="the demo's run time")
    parser.add_argument("--port", type=int, default=47474, help="the bridge's output port")
    parser.add_argument("--group", default="127.0.0.1", help="the bridge's output address")
    parser.add_argument("--resolution", default="", help="the baked video's WxH")
    args = parser.parse_args()
    print("\n" + summary(args.out, args.seconds, args.port, args.group, args.resolution))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
