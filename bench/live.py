"""Live tick speed on Lucy, over a real stream from the real bridge.

The bridge (``python -m lucy_live.bridge run``, the virtual performer and camera in real
time) streams the wire format over UDP on loopback into a live session in the real
``bpy``; the bench calls the session's tick (what ``bpy.app.timers`` calls in a desktop
Blender) as that timer would, once per studio frame (the bridge's 30 fps timecode; the
session is locked to it), and times, per tick that applied a pose: the tick itself (align
and interpolate the frame for now-minus-delay, the one-frame solve, the one-frame pose
channels, the pose write and the camera), then Blender's depsgraph evaluation of the
result (``view_layer.update()``). Decoding happens on the receiver's thread as datagrams
arrive, not in the tick; its cost per datagram is measured separately. A stage breakdown
is timed on the same frames with the same public pieces.

Then the frame lock: for each of 25, 29.97 drop-frame and 59.94 drop-frame timecode, the
bridge streams with that rate and the session ticks as Blender's timer would call it
(each tick, then the scene evaluated, then a sleep of what the tick asks for,
``seconds_to_next_tick``) for ``--lock-seconds``: frames shown, repeated and skipped
against the studio frame clock, and the tick's phase against it (|phase - target|,
median and p99, in frames and ms).

    .venv/bin/python bench/live.py [--ticks 2000] [--lock-seconds 60]

Results go to ``docs/bench-live.md``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PERFORMER = "sim://calisthenics?height=1.70&seed=1"


def _bridge(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tempfile.gettempdir(),
    )


def _ms(values) -> tuple[float, float, float]:
    a = np.asarray(values) * 1000
    return float(np.median(a)), float(np.percentile(a, 95)), float(np.percentile(a, 99))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=1500)
    parser.add_argument("--lock-seconds", type=float, default=60.0)
    parser.add_argument("--json", help="also write the figures as JSON here")
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-live.md"))
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="lucy-bench-live-"))
    os.environ.setdefault("BLENDER_USER_RESOURCES", str(work / "blender-user"))
    profile_path = work / "performer.json"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "profile",
            PERFORMER,
            "--out",
            str(profile_path),
        ],
        check=True,
        capture_output=True,
    )

    import bpy

    from lucy_live.addon.blender.extension_loader import load_checkout_as_extension

    ext = load_checkout_as_extension(REPO)

    def module(name):
        return importlib.import_module(f"{ext.__name__}.{name}")

    live = module("addon.blender.live_session")
    profile = module("addon.core.profile").PerformerProfile.load(profile_path)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    rig = module("rigs.build_lucy").build_lucy_rig(scene)
    session = live.LiveSession(rig.name, profile, port=0).start()
    seconds = int(args.ticks / 30 + 10)
    config = work / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    process = _bridge("run", "--config", str(config), "--seconds", str(seconds))
    tick_s, depsgraph_s, both_s = [], [], []
    stages: dict[str, list[float]] = {}
    try:
        while session.status.applied < 5 and process.poll() is None:
            session.tick(scene)
            time.sleep(0.01)
        while len(tick_s) < args.ticks and process.poll() is None:
            start = time.perf_counter()
            applied = session.tick(scene)
            middle = time.perf_counter()
            bpy.context.view_layer.update()
            end = time.perf_counter()
            if applied:
                tick_s.append(middle - start)
                depsgraph_s.append(end - middle)
                both_s.append(end - start)
                for name, seconds in session.stage_s.items():
                    stages.setdefault(name, []).append(seconds)
            time.sleep(session.seconds_to_next_tick(scene))
        stats = session.receiver.stats()
    finally:
        session.stop()
        process.kill()
        process.communicate()
    if len(tick_s) < args.ticks:
        print(f"only {len(tick_s)} ticks applied before the bridge ended", file=sys.stderr)
    locks = [
        frame_lock_run(bpy, live, rig, profile, work, rate, args.lock_seconds)
        for rate in (("25", 25.0), ("29.97df", 30000 / 1001), ("59.94df", 60000 / 1001))
        if args.lock_seconds > 0
    ]

    wire = module("common.wire")
    frame = wire.Frame(sequence=1, capture_time_ns=1)
    frame.status[:] = wire.STATUS_OK
    datagram = wire.encode(frame)
    decode_s = []
    for _ in range(500):
        start = time.perf_counter()
        wire.decode(datagram)
        decode_s.append(time.perf_counter() - start)
    stages["decode"] = decode_s

    tick, deps, both = _ms(tick_s), _ms(depsgraph_s), _ms(both_s)
    lines = [
        "# Live tick on Lucy, over a real bridge stream",
        "",
        "Generated by `bench/live.py` (do not edit by hand). The real bridge streams the "
        "virtual performer and camera in real time over UDP on loopback; the live session "
        "in the real `bpy` 5.0 module ticks as Blender's timer would, once per studio frame "
        "(30 fps timecode, locked); "
        f"{len(tick_s)} applied ticks. Machine: {platform.machine()}, Python "
        f"{platform.python_version()}; a shared 2-core build machine.",
        "",
        "| measure | median (ms) | p95 (ms) | p99 (ms) | target |",
        "|---|---|---|---|---|",
        f"| tick (align, solve, channels, write, camera) | {tick[0]:.3f} | {tick[1]:.3f} | "
        f"{tick[2]:.3f} | median under 0.8 |",
        f"| depsgraph evaluation | {deps[0]:.3f} | {deps[1]:.3f} | {deps[2]:.3f} | |",
        f"| tick + depsgraph | {both[0]:.3f} | {both[1]:.3f} | {both[2]:.3f} | "
        "median under 1.5, p99 under 3 |",
        "",
        "Stages of the same ticks, timed by the session itself (median, ms): "
        + ", ".join(f"{name} {np.median(v) * 1000:.3f}" for name, v in stages.items())
        + " (align: the frame for now-minus-delay from the ring, interpolated; decode: one "
        "datagram, timed alone; it runs on the receiver's thread, not in the tick).",
        "",
        f"Link over the run: {stats.received} frames received, {stats.lost} lost, "
        f"{stats.late} late, {stats.malformed} malformed; transit median "
        f"{stats.transit_median_ms} ms.",
        "",
        *frame_lock_lines(locks, args.lock_seconds),
    ]
    text = "\n".join(lines)
    if args.json:
        Path(args.json).write_text(
            json.dumps({"tick_ms": tick, "tick_and_depsgraph_ms": both, "frame_lock": locks})
        )
    Path(args.out).write_text(text)
    print(text)
    return 0


def frame_lock_run(bpy, live, rig, profile, work: Path, rate, seconds: float) -> dict:
    """One rate's frame-lock figures: the bridge streams with ``rate`` (spelling, fps)
    timecode, the session ticks as the timer would for ``seconds``."""
    spelling, fps = rate
    scene = bpy.context.scene
    session = live.LiveSession(rig.name, profile, port=0).start()
    config = work / f"studio-{spelling}.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
        f'[timecode]\nrate = "{spelling}"\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    process = _bridge("run", "--config", str(config), "--seconds", str(int(seconds + 15)))
    tick_s = []
    try:
        deadline = time.monotonic() + 15
        while session.status.applied < 5 and time.monotonic() < deadline:
            session.tick(scene)
            time.sleep(0.01)
        session.frame_lock = live.FrameLock()  # count from here: the warm-up is not scored
        end = time.monotonic() + seconds
        while time.monotonic() < end and process.poll() is None:
            start = time.perf_counter()
            if session.tick(scene):
                tick_s.append(time.perf_counter() - start)
            bpy.context.view_layer.update()
            time.sleep(session.seconds_to_next_tick(scene))
        lock = session.frame_lock_stats()
        status = session.status
    finally:
        session.stop()
        process.kill()
        process.communicate()
    frame_ms = 1000 / fps
    median, p99 = lock.phase_median_frames, lock.phase_p99_frames
    return {
        "rate": spelling,
        "seconds": seconds,
        "locked": status.locked,
        "shown": lock.shown,
        "expected": round(seconds * fps),
        "repeated": lock.repeated,
        "skipped": lock.skipped,
        "late": status.late,
        "phase_median_frames": median,
        "phase_p99_frames": p99,
        "phase_median_ms": None if median is None else median * frame_ms,
        "phase_p99_ms": None if p99 is None else p99 * frame_ms,
        "tick_median_ms": float(np.median(tick_s) * 1000) if tick_s else None,
    }


def frame_lock_lines(locks: list[dict], seconds: float) -> list[str]:
    if not locks:
        return []
    lines = [
        "## Frame lock",
        "",
        f"Each rate for {seconds:.0f} s: the bridge stamps that timecode, the session ticks "
        "as Blender's timer calls it (tick, scene evaluation, then the wait the tick asks "
        "for) and counts against the studio frame clock. Phase: |the tick's moment in its "
        "frame - the target (a quarter frame after the frame starts)|. Goal: 0 skipped, 0 "
        "repeated, phase p99 under a quarter frame.",
        "",
        "| rate | locked | frames shown (expected) | repeated | skipped | late | "
        "phase median (frame, ms) | phase p99 (frame, ms) | goal met | tick median (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in locks:
        met = r["repeated"] == 0 and r["skipped"] == 0 and (r["phase_p99_frames"] or 1) < 0.25
        lines.append(
            f"| {r['rate']} | {r['locked']} | {r['shown']} ({r['expected']}) | {r['repeated']} | "
            f"{r['skipped']} | {r['late']} | {r['phase_median_frames']:.3f}, "
            f"{r['phase_median_ms']:.2f} | {r['phase_p99_frames']:.3f}, {r['phase_p99_ms']:.2f} | "
            f"{'yes' if met else 'no'} | {r['tick_median_ms']:.3f} |"
        )
    lines.append("")
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
