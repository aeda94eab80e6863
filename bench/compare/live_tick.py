"""The live tick's cost here against another checkout's, side by side in one run.

Each checkout's own live session (its ``addon/blender/live_session.LiveSession`` loaded
the way Blender loads the extension, in that checkout's ``.venv``) drives Lucy from the
real bridge (virtual performer and camera, 30 fps timecode) while this script's driver
calls its tick once per studio frame (30 Hz: what Blender's timer does once locked, and
what a scene at 30 fps does free) and times the ticks that applied a pose. Checkouts
alternate, ``--rounds`` times each, on one machine in one run; this checkout is timed both
locked to the studio clock and free (``lock_to_studio=False``), in alternating 5 s blocks.
Not run by ``make bench`` (it needs a baseline checkout):

    git worktree add --detach /tmp/before <commit> && (cd /tmp/before && make setup)
    .venv/bin/python bench/compare/live_tick.py --baseline /tmp/before [--rounds 3]

Why not ``bench/live.py`` twice: it ticks at 120 Hz, and a locked session applies one
tick per studio frame, so its applied ticks would run with caches three idle ticks cold
while a free baseline's run back to back; the cost of a tick depends on that.

Results go to ``docs/bench-live-compare.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PERFORMER = "sim://calisthenics?height=1.70&seed=1"

DRIVER = r"""
import importlib, json, statistics, subprocess, sys, tempfile, time
from pathlib import Path
repo, seconds, hz = Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
import bpy
from lucy_live.addon.blender.extension_loader import load_checkout_as_extension
ext = load_checkout_as_extension(repo)
module = lambda name: importlib.import_module(f"{ext.__name__}.{name}")
live = module("addon.blender.live_session")
performer = sys.argv[4]
work = Path(tempfile.mkdtemp(prefix="lucy-compare-"))
subprocess.run([sys.executable, "-m", "lucy_live.bridge", "profile", performer, "--out",
                str(work / "p.json")], check=True, capture_output=True)
profile = module("addon.core.profile").PerformerProfile.load(work / "p.json")
bpy.ops.wm.read_homefile(use_empty=True)
scene = bpy.context.scene
rig = module("rigs.build_lucy").build_lucy_rig(scene)
session = live.LiveSession(rig.name, profile, port=0).start()
(work / "s.toml").write_text(
    f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
    f'[[device]]\nname = "performer"\nurl = "{performer}"\n'
    '[[device]]\nname = "camera"\nurl = "sim://camera?seed=1"\n')
bridge = subprocess.Popen([sys.executable, "-m", "lucy_live.bridge", "run", "--config",
                           str(work / "s.toml"), "--seconds", str(int(seconds * 2 + 20))],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
while session.status.applied < 5:
    session.tick(scene)
    time.sleep(0.01)
modes = ["locked", "free"] if hasattr(session, "lock_to_studio") else ["baseline"]
times = {mode: [] for mode in modes}
blocks = max(2, int(seconds / 5)) * len(modes)
for block in range(blocks):
    mode = modes[block % len(modes)]
    if mode != "baseline":
        session.lock_to_studio = mode == "locked"
    end = time.monotonic() + 5
    while time.monotonic() < end:
        start = time.perf_counter()
        applied = session.tick(scene)
        ticked = time.perf_counter()
        bpy.context.view_layer.update()
        if applied:
            times[mode].append(ticked - start)
        time.sleep(max(0.0, 1 / hz - (time.perf_counter() - start)))
session.stop()
bridge.kill()
print(json.dumps({mode: statistics.median(v) * 1000 for mode, v in times.items()}))
"""


def run_once(checkout: Path, seconds: float) -> dict:
    python = checkout / ".venv" / "bin" / "python"
    done = subprocess.run(
        [str(python), "-c", DRIVER, str(checkout), str(seconds), "30", PERFORMER],
        check=True,
        capture_output=True,
        text=True,
        cwd=checkout,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def _revision(checkout: Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    return done.stdout.strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="the other checkout")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=30.0, help="per checkout and round")
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-live-compare.md"))
    args = parser.parse_args()
    rows, base, locked, free = [], [], [], []
    for round_ in range(args.rounds):
        b = run_once(args.baseline.resolve(), args.seconds)["baseline"]
        here = run_once(REPO, args.seconds)
        base.append(b)
        locked.append(here["locked"])
        free.append(here["free"])
        rows.append(f"| {round_ + 1} | {b:.3f} | {here['locked']:.3f} | {here['free']:.3f} |")
        print(rows[-1], file=sys.stderr)
    b, lk, fr = statistics.median(base), statistics.median(locked), statistics.median(free)
    lines = [
        "# Live tick: this checkout against a baseline, side by side",
        "",
        "Generated by `bench/compare/live_tick.py` (do not edit by hand; see its docstring "
        f"for the method): the baseline ({_revision(args.baseline)}) and this checkout "
        f"({_revision(REPO)}), alternately, {args.rounds} rounds of {args.seconds:.0f} s each, "
        "one tick per studio frame (30 Hz), the median of the applied ticks (ms), on one "
        "machine in one run (a shared 2-core build machine).",
        "",
        "| round | baseline | this, locked | this, free |",
        "|---|---|---|---|",
        *rows,
        "",
        f"Median of the rounds: baseline {b:.3f} ms, locked {lk:.3f} ms (ratio {lk / b:.3f}), "
        f"free {fr:.3f} ms (ratio {fr / b:.3f}).",
        "",
    ]
    text = "\n".join(lines)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
