"""Benchmark: bake a 10-minute take (18,000 frames at 30 fps) onto Lucy's full rig.

Side by side in one run, on the same motion:

- ``lucy bake`` path: read the take, resample, retarget with the core in one vectorised
  pass, convert to pose channels, write keys with ``keyframe_points.add`` +
  ``foreach_set`` into a slotted action (median of several runs);
- Blender's own baker: the same solved motion applied live frame by frame (a
  ``frame_change_pre`` handler writing the pose bones, as live driving does) and
  ``bpy.ops.nla.bake`` with visual keying over the same frames (``--blender-runs``, median).

- the same bake on a take ``--long-seconds`` long (a one-hour rehearsal): its cost
  against the short take's (linear in the take's length?), in the same process;
- the whole ``lucy bake`` command (build Lucy, bake, save the .blend) as a subprocess on
  each take, with its peak memory (the child's peak resident set, ``getrusage``).

Writes ``docs/bench-bake.md``. Run: ``make bench`` or ``.venv/bin/python bench/bake.py``
(``--seconds`` for a shorter take while developing, ``--long-seconds 0`` to skip the
long take, ``--takes DIR`` to keep the recorded takes for the next run).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def record_take(path: Path, seconds: float) -> None:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--source",
            "sim://calisthenics?height=1.70&seed=1&speed=max",
            "--out",
            str(path),
            "--seconds",
            str(seconds),
            "--quiet-network",
        ],
        check=True,
        capture_output=True,
        cwd=REPO,
    )


def take_of(directory: Path, seconds: float) -> Path:
    """The take of ``seconds`` in ``directory``, recorded when it is not there yet."""
    path = directory / f"calisthenics-{seconds:g}s.take"
    if not path.exists():
        started = time.perf_counter()
        record_take(path.with_suffix(".part"), seconds)
        path.with_suffix(".part").rename(path)
        print(
            f"recorded {path.name}: {path.stat().st_size / 1e6:.1f} MB in "
            f"{time.perf_counter() - started:.1f} s",
            flush=True,
        )
    return path


MEASURE = """
import json, resource, subprocess, sys, time
t0 = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
print(json.dumps({"rc": done.returncode, "wall_s": wall, "peak_bytes": peak,
                  "tail": (done.stdout + done.stderr)[-2000:]}))
"""


STAGES = """
import importlib, json, sys
from pathlib import Path
import bpy
from lucy_live.addon.blender.extension_loader import load_checkout_as_extension

def peak():  # this process's peak resident memory so far (bytes; Linux)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return 0

ext = load_checkout_as_extension(Path(sys.argv[1]))
module = lambda name: importlib.import_module(f"{ext.__name__}.{name}")
bake = module("addon.blender.bake")
bpy.ops.wm.read_homefile(use_empty=True)
rig = module("rigs.build_lucy").build_lucy_rig(bpy.context.scene)
before = peak()
options = bake.BakeOptions(target="fk", fps=30, start_frame=1)
bake.bake_take(sys.argv[2], rig, bpy.context.scene, options, report=lambda *a: None)
baked = peak()
module("addon.commands").save_blend(sys.argv[3])  # as `lucy bake` saves
print(json.dumps({"rig": before, "baked": baked, "saved": peak()}), flush=True)
import os
os._exit(0)  # Blender 4.5's own exit can hang (tests/conftest.py, pytest_unconfigure)
"""


def peak_by_stage(take: Path, out: Path) -> dict:
    """Peak resident memory (bytes) of a bake in a fresh process after building Lucy,
    after the bake, and after saving the .blend (Linux ``/proc``; zeros elsewhere)."""
    done = subprocess.run(
        [sys.executable, "-c", STAGES, str(REPO), str(take), str(out)],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def lucy_bake_process(take: Path, out: Path) -> dict:
    """Run ``lucy bake`` (FK, 30 fps) as a child of a fresh interpreter; its wall time and
    peak resident memory (bytes, the whole process: Blender, the add-on, the keys)."""
    command = [
        sys.executable,
        "-m",
        "lucy_live.addon.cli",
        "bake",
        str(take),
        "--out",
        str(out),
        "--target",
        "fk",
        "--fps",
        "30",
        "--start-frame",
        "1",
    ]
    done = subprocess.run(
        [sys.executable, "-c", MEASURE, *command],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if result["rc"] != 0:
        raise RuntimeError(f"lucy bake failed: {result['tail']}")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="take length (s)")
    parser.add_argument("--runs", type=int, default=9, help="runs of our bake (median)")
    parser.add_argument(
        "--long-seconds", type=float, default=3600.0, help="the long take's length (s); 0: skip it"
    )
    parser.add_argument("--long-runs", type=int, default=5, help="runs of the long take (median)")
    parser.add_argument(
        "--blender-runs", type=int, default=3, help="runs of bpy.ops.nla.bake (median)"
    )
    parser.add_argument("--takes", type=Path, help="keep (and reuse) the recorded takes here")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "bench-bake.md")
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="lucy-bench-bake-"))
    os.environ.setdefault("BLENDER_USER_RESOURCES", str(work / "blender-user"))
    takes = args.takes or work
    takes.mkdir(parents=True, exist_ok=True)
    take = take_of(takes, args.seconds)
    long_take = take_of(takes, args.long_seconds) if args.long_seconds else None

    # The whole command, each take, before this process loads Blender (one run each).
    processes = {"short": lucy_bake_process(take, work / "short.blend")}
    if long_take is not None:
        processes["long"] = lucy_bake_process(long_take, work / "long.blend")
    stages = peak_by_stage(long_take or take, work / "stages.blend")
    for key, p in processes.items():
        print(
            f"lucy bake ({key}): {p['wall_s']:.1f} s, peak {p['peak_bytes'] / 2**30:.2f} GiB",
            flush=True,
        )

    import bpy

    from lucy_live.addon.blender.extension_loader import load_checkout_as_extension

    ext = load_checkout_as_extension(REPO)

    def module(name):
        return importlib.import_module(f"{ext.__name__}.{name}")

    bake = module("addon.blender.bake")
    build = module("rigs.build_lucy")
    rig_pose = module("addon.blender.rig_pose")
    pose_space = module("addon.core.pose_space")
    character_module = module("addon.blender.character")
    take_io = module("addon.take_io")

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    rig = build.build_lucy_rig(scene)
    fk = module("addon.core.methods").DriveTarget.FK
    options = bake.BakeOptions(target=fk, fps=30, start_frame=1)  # the keys at 1..

    def forget_earlier_bakes() -> None:
        """Each run bakes as a fresh ``lucy bake`` would: the actions of earlier runs
        (hundreds of megabytes of keys each) are removed first."""
        if rig.animation_data is not None:
            rig.animation_data.action = None
        for action in list(bpy.data.actions):
            bpy.data.actions.remove(action)

    # The long take's runs spread evenly among the short take's, so that the machine's
    # drift over the minutes of the run reaches both medians alike.
    long_runs = max(args.long_runs, 1) if long_take is not None else 0
    schedule = ["short"] * args.runs
    for k in range(long_runs):
        schedule.insert(round((k + 1) * len(schedule) / (long_runs + 1)), "long")
    ours, steps = [], []
    long_result = long_time = None
    long_times: list[float] = []
    for which in schedule:
        forget_earlier_bakes()
        path = take if which == "short" else long_take
        t0 = time.perf_counter()
        outcome = bake.bake_take(path, rig, scene, options, report=lambda *a: None)
        elapsed = time.perf_counter() - t0
        if which == "short":
            result = outcome
            ours.append(elapsed)
            steps.append(outcome.timings_s)
            print(f"our bake run {len(ours)}: {elapsed:.2f} s for {outcome.frames} frames")
        else:
            long_result = outcome
            long_times.append(elapsed)
            print(f"our bake, long take run {len(long_times)}: {elapsed:.2f} s")
    if long_times:
        long_time = statistics.median(long_times)
        forget_earlier_bakes()
        result = bake.bake_take(take, rig, scene, options, report=lambda *a: None)
    frames = result.frames
    curves = len(module("addon.blender.action_writer").channelbag_for(rig).fcurves)

    # Blender's baker on the same solved motion, applied live frame by frame.
    character = character_module.character_from_armature(rig)
    arrays = take_io.load_take(take)
    _, pose, _, _, _ = bake.solve_take(arrays, 30, character, options, None)
    arm = rig_pose.rig_arrays(rig)
    rig_channels = module("addon.core.rig_channels")
    channel_plan = rig_channels.build_channel_plan(
        character, arm.names, arm.rest, arm.parents, set(arm.names), fk
    )
    deltas, heads = rig_channels.armature_space_pose(channel_plan, pose)
    quat = module("common.rotation_arrays")
    rotation, location = pose_space.local_channels(
        deltas, heads, quat.from_matrix(arm.rest[:, :3, :3]), arm.rest[:, :3, 3], arm.parents
    )
    rig.animation_data.action = None
    ik_fk = module("rigs.lucy_layout").IK_FK_PROPERTY
    for pb in rig.pose.bones:
        if ik_fk in pb:
            pb[ik_fk] = 0.0
    everything = range(len(arm.names))

    def live(scene_, depsgraph=None):
        index = scene_.frame_current - 1
        if 0 <= index < frames:
            rig_pose.apply_pose(rig, everything, rotation[index], location[index])

    bpy.app.handlers.frame_change_pre.append(live)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="POSE")
    blender_times = []
    for run in range(max(args.blender_runs, 1)):
        for action in list(bpy.data.actions):  # the last run's baked action
            bpy.data.actions.remove(action)
        t0 = time.perf_counter()
        bpy.ops.nla.bake(
            frame_start=1,
            frame_end=frames,
            only_selected=False,
            visual_keying=True,
            clear_constraints=False,
            bake_types={"POSE"},
        )
        blender_times.append(time.perf_counter() - t0)
        print(f"bpy.ops.nla.bake run {run + 1}: {blender_times[-1]:.2f} s for {frames} frames")
    blender = statistics.median(blender_times)
    bpy.app.handlers.frame_change_pre.remove(live)
    bpy.ops.object.mode_set(mode="OBJECT")

    median = statistics.median(ours)
    ratio = blender / median
    step_medians = {k: statistics.median(s[k] for s in steps) for k in steps[0]}
    gib = 2**30
    lines = [
        "# Bake benchmark",
        "",
        f"Made by `bench/bake.py` on {time.strftime('%Y-%m-%d')}: Blender "
        f"{bpy.app.version_string}, Python {platform.python_version()}, "
        f"{platform.machine()}, {os.cpu_count()} CPUs ({platform.processor() or 'unknown'}).",
        "",
        f"Take: `sim://calisthenics` (1.70 m performer), {args.seconds:g} s recorded by the "
        f"bridge, baked at 30 fps = **{frames} frames** onto Lucy's full rig "
        f"({len(arm.names)} bones; FK target: {curves} F-curves, "
        f"{curves * frames:,} keys). The bake streams the take in blocks of "
        f"{bake.BLOCK_FRAMES} frames (read, resample, solve, convert), keys written once "
        "per curve. The solver runs a block ahead on a worker thread while the main thread "
        "converts: *retarget* (the worker's busy time) and *convert* overlap, "
        "*retarget_and_convert* is their wall time; the steps do not add up to the total.",
        "",
        "| | time (s) |",
        "|---|---|",
        f"| `lucy bake` (median of {args.runs}: read, resample, retarget, keys) | "
        f"**{median:.2f}** |",
    ]
    lines += [f"| &nbsp;&nbsp;{k} | {v:.2f} |" for k, v in step_medians.items()]
    lines += [
        f"| `bpy.ops.nla.bake`, visual keying, motion applied live per frame (median of "
        f"{len(blender_times)}: {', '.join(f'{t:.1f}' for t in blender_times)}) | "
        f"{blender:.2f} |",
        "",
        f"**Ratio: {ratio:.1f}x faster** than Blender's own baker (goal: 30x or more: "
        f"{'met' if ratio >= 30 else 'not met'}). Target: under 1.5 s "
        f"({'met' if median < 1.5 else 'not met'}).",
        "",
        f"All runs of ours: {', '.join(f'{t:.2f}' for t in ours)} s.",
        "",
    ]
    if long_result is not None:
        growth = long_time / median
        length = long_result.frames / frames
        long_steps = ", ".join(f"{k} {v:.2f}" for k, v in long_result.timings_s.items())
        lines += [
            "## A long take",
            "",
            f"{args.long_seconds:g} s = {long_result.frames} frames "
            f"({length:.1f}x the frames), same process, its runs spread among the short "
            f"take's, median of {len(long_times)} "
            f"({', '.join(f'{t:.2f}' for t in long_times)} s): **{long_time:.2f} s**, "
            f"**{growth:.2f}x** the {args.seconds:g} s take (goal: at most 6.6x: "
            f"{'met' if growth <= 6.6 else 'not met'}). Steps of the last run (s): {long_steps}.",
            "",
        ]
    lines += [
        "## The whole `lucy bake` process",
        "",
        "Build Lucy, bake (FK, 30 fps), save the .blend; a subprocess, one run each, peak "
        "resident memory from `getrusage(RUSAGE_CHILDREN)`.",
        "",
        "| take | wall (s) | peak memory (GiB) |",
        "|---|---|---|",
        f"| {args.seconds:g} s | {processes['short']['wall_s']:.1f} | "
        f"{processes['short']['peak_bytes'] / gib:.2f} |",
    ]
    if "long" in processes:
        peak = processes["long"]["peak_bytes"] / gib
        lines += [
            f"| {args.long_seconds:g} s | {processes['long']['wall_s']:.1f} | **{peak:.2f}** |",
            "",
            f"Goal: under 2.6 GiB for the long take: {'met' if peak < 2.6 else 'not met'} "
            "(set before the bake check, whose evaluation copies the action's keys).",
        ]
    lines += [
        "",
        f"Where the {(args.long_seconds or args.seconds):g} s take's memory goes (a fresh "
        "process, peak resident memory after each stage, GiB): Blender with Lucy built "
        f"{stages['rig'] / gib:.2f}; after the bake {stages['baked'] / gib:.2f}; after "
        f"saving the .blend {stages['saved'] / gib:.2f}. The save is Blender's public "
        "`bpy.ops.wm.save_as_mainfile`, and `bpy.ops` evaluates the view layer around every "
        "operator: after a bake that makes the depsgraph's copy of the new action, every "
        "key a second time (*after saving* against *after the bake*). No public way saves "
        "without it on Blender 4.5, 5.0 or 5.3 (`bpy.data.libraries.write` copies every "
        "datablock too, and drops the interface; the private `_bpy.ops.call` that skipped "
        "the evaluation is gone in 5.3). The bake check of `lucy bake` evaluates the scene "
        "anyway, so the whole command's peak above is the same with either save; "
        "`--no-check` pays the copy at the save. Each Blender's figures: "
        "`docs/bench-bake-versions.md` (`bench/bake_versions.py`).",
    ]
    lines.append("")
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}: ours {median:.2f} s, nla.bake {blender:.2f} s, ratio {ratio:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
