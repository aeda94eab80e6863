"""Live tick speed on Lucy, over a real stream from the real bridge.

The bridge (``python -m lucy_live.bridge run``, the virtual performer and camera in real
time) streams wire v1 over UDP on loopback into a live session in the real ``bpy``;
the bench calls the session's tick (what ``bpy.app.timers`` calls in a desktop Blender)
at about 120 Hz and times, per tick: the tick itself (align and interpolate the frame for
now-minus-delay, the one-frame solve, the one-frame pose channels, the pose write and
the camera), then Blender's depsgraph evaluation of the result (``view_layer.update()``).
Decoding happens on the receiver's thread as datagrams arrive, not in the tick; its cost
per datagram is measured separately. A stage breakdown is timed on the same frames with
the same public pieces.

    .venv/bin/python bench/live.py [--ticks 2000]

Results go to ``docs/bench-live.md``.
"""

from __future__ import annotations

import argparse
import importlib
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
    parser.add_argument("--ticks", type=int, default=2000)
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
    seconds = int(args.ticks / 120 + 10)
    config = work / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
        f'[[device]]\nname = "performer"\nurl = "{PERFORMER}"\n'
        '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n'
    )
    process = _bridge("run", "--config", str(config), "--seconds", str(seconds))
    tick_s, depsgraph_s, both_s = [], [], []
    samples = []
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
                if len(samples) < 300:
                    samples.append(session.receiver.sample_now(body_delay_s=2 / 30))
            time.sleep(max(0.0, 1 / 120 - (time.perf_counter() - start)))
        stats = session.receiver.stats()
    finally:
        session.stop()
        process.kill()
        process.communicate()
    if len(tick_s) < args.ticks:
        print(f"only {len(tick_s)} ticks applied before the bridge ended", file=sys.stderr)

    # Stage breakdown on recorded samples, with the same public pieces the tick uses.
    wire = module("bridge.wire")
    retarget = module("addon.core.retarget")
    rig_channels = module("addon.core.rig_channels")
    rig_pose = module("addon.blender.rig_pose")
    character = module("addon.blender.character").character_from_armature(rig)
    arrays = rig_pose.rig_arrays(rig)
    deform = {b.name for b in rig.data.bones if b.use_deform}
    plan = rig_channels.build_channel_plan(
        character, arrays.names, arrays.rest, arrays.parents, deform, "ik"
    )
    solver = retarget.Retargeter(profile, character)
    stages = {"align": [], "solve": [], "channels": [], "write": [], "decode": []}
    frame = wire.Frame(sequence=1, capture_time_ns=1)
    frame.status[:] = wire.STATUS_OK
    datagram = wire.encode(frame)
    previous = None
    for sample in samples:
        if sample is None:
            continue
        t0 = time.perf_counter()
        sensors = sample.to_sensor_samples()
        t1 = time.perf_counter()
        pose = solver.solve(sensors)
        t2 = time.perf_counter()
        rotation, location = rig_channels.channels_one(plan, pose, previous)
        previous = rotation
        t3 = time.perf_counter()
        rig_pose.apply_pose(rig, plan.rotated, rotation=rotation[0])
        rig_pose.apply_pose(rig, plan.located, location=location[0])
        t4 = time.perf_counter()
        wire.decode(datagram)
        t5 = time.perf_counter()
        for name, value in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
            stages[name].append(value)

    tick, deps, both = _ms(tick_s), _ms(depsgraph_s), _ms(both_s)
    lines = [
        "# Live tick on Lucy, over a real bridge stream",
        "",
        "Generated by `bench/live.py` (do not edit by hand). The real bridge streams the "
        "virtual performer and camera in real time over UDP on loopback; the live session "
        "in the real `bpy` 5.0 module ticks at about 120 Hz; "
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
        "Stages of the tick, timed alone on the same frames (median, ms): "
        + ", ".join(f"{name} {np.median(v) * 1000:.3f}" for name, v in stages.items())
        + " (decode: one datagram, on the receiver's thread, not in the tick).",
        "",
        f"Link over the run: {stats.received} frames received, {stats.lost} lost, "
        f"{stats.late} late, {stats.malformed} malformed; transit median "
        f"{stats.transit_median_ms} ms.",
        "",
    ]
    text = "\n".join(lines)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
