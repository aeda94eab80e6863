"""Solver speed: this checkout beside an earlier revision, and the float path beside the
batch path at one frame.

Revisions: each revision runs in its own subprocess (two copies of one package cannot share a
process): the earlier one from a temporary ``git worktree`` imported as ``lucy_live``
ahead of the editable install. Rounds alternate old, new, old, new, ... so that machine
noise falls on both; the table gives the median over rounds of each round's median.

Measured on the bench's take (``sim://calisthenics?height=1.7&seed=1``, 60 Hz): one live
frame (frames 50-599 of the take, each solved alone, in order) for the tables solver and
the naive baseline, and an 18,000-frame take solved at once (best of 3 per round).

Paths (``--paths``): in this checkout, one process, the same frames solved one at a time
by the live path (:mod:`lucy_live.addon.core.solver.live`, Python floats) and by the batch
path at N = 1 (``solve(..., path="batch")``), and converted to rig channels by
``channels_one`` and by ``channels`` at N = 1; the two are alternated frame by frame (which
goes first alternates by repetition), so machine noise falls on both, and the table gives
the medians and their ratio. It answers whether the float path earns its code: the tick's
solve and channels stages (``docs/bench-live.md``) scaled by the measured ratio give the
tick the batch path would make.

    .venv/bin/python bench/solver.py [--baseline REV] [--rounds 5] [--paths-only]
        [--repeats 20]

Results go to ``docs/bench-solver.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_BASELINE = "261d70e"  # main before the solver package (issue 8)

# Runs inside each subprocess; only names both revisions have.
PROBE = r"""
import json, sys, time
import numpy as np
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.bridge.performers import open_performer
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

lucy = Character.from_layout(LUCY_LAYOUT)
performer = open_performer("sim://calisthenics?height=1.7&seed=1")
profile = PerformerProfile.from_dict(performer.calibration())
take = performer.sample(np.arange(18000) / performer.rate_hz)
kind = type(take)
frames = [
    kind(take.times_s[i : i + 1], take.positions[i : i + 1], take.orientations[i : i + 1],
         take.valid[i : i + 1], take.strain[i : i + 1])
    for i in range(600)
]
out = {"package": __import__("lucy_live").__file__}
for name, method in (("tables", Retargeter), ("naive", NaiveRetargeter)):
    solver = method(profile, lucy)
    times = []
    for one in frames:
        start = time.perf_counter()
        solver.solve(one)
        times.append(time.perf_counter() - start)
    out[name + "_frame_ms"] = float(np.median(times[50:]) * 1000)
    whole = []
    for _ in range(3):
        solver = method(profile, lucy)
        start = time.perf_counter()
        solver.solve(take)
        whole.append(time.perf_counter() - start)
    out[name + "_take_s"] = min(whole)
print(json.dumps(out))
"""


def run_probe(package_parent: Path | None) -> dict:
    """The probe in a fresh interpreter; ``package_parent`` holds a ``lucy_live`` link to
    the revision to measure (None: this checkout, through the editable install)."""
    prefix = f"import sys; sys.path.insert(0, {str(package_parent)!r})\n" if package_parent else ""
    result = subprocess.run(
        [sys.executable, "-c", prefix + PROBE],
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),  # never the checkout: no stray top-level imports
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


PATHS_HEADING = "## One frame: the float path beside the batch path at N = 1"
LIVE_BENCH = REPO / "docs" / "bench-live.md"


def compare_paths(repeats: int) -> dict:
    """Medians (ms) of one frame by the float path and by the batch path at N = 1, for the
    tables solver, the naive baseline and the rig channels, alternated in one loop."""
    import numpy as np

    from lucy_live.addon.core.character import Character
    from lucy_live.addon.core.profile import PerformerProfile
    from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
    from lucy_live.addon.core.rig_channels import build_channel_plan, channels, channels_one
    from lucy_live.bridge.performers import open_performer
    from lucy_live.common import rotation_arrays as quat
    from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

    lucy = Character.from_layout(LUCY_LAYOUT)
    performer = open_performer("sim://calisthenics?height=1.7&seed=1")
    profile = PerformerProfile.from_dict(performer.calibration())
    take = performer.sample(np.arange(600) / performer.rate_hz)
    kind = type(take)
    frames = [
        kind(
            *(
                field[i : i + 1]
                for field in (
                    take.times_s,
                    take.positions,
                    take.orientations,
                    take.valid,
                    take.strain,
                )
            )
        )
        for i in range(600)
    ]
    rest = np.zeros((len(lucy.bone_names), 4, 4))
    rest[:, :3, :3] = quat.to_matrix(lucy.rest_orientations)
    rest[:, :3, 3] = lucy.rest_heads
    rest[:, 3, 3] = 1.0
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    channel_plan = build_channel_plan(lucy, lucy.bone_names, rest, lucy.parents, deform, "ik")
    clock = time.perf_counter
    out = {}
    for name, method in (("tables", Retargeter), ("naive", NaiveRetargeter)):
        by_path = {"live": method(profile, lucy), "batch": method(profile, lucy)}
        times: dict[str, list[float]] = {
            "live": [],
            "batch": [],
            "channels_one": [],
            "channels": [],
        }
        for repeat in range(repeats):
            order = ("live", "batch") if repeat % 2 == 0 else ("batch", "live")
            for solver in by_path.values():
                solver.reset()
            for i, one in enumerate(frames):
                for path in order:
                    start = clock()
                    pose = by_path[path].solve(one, path=path)
                    times[path].append((i, clock() - start))
                if name != "tables":
                    continue
                for convert, label in ((channels_one, "channels_one"), (channels, "channels")):
                    start = clock()
                    convert(channel_plan, pose)
                    times[label].append((i, clock() - start))
        for label, samples in times.items():
            if samples:  # frames 50-599 (the filters and the planter settled), as the probe
                out[f"{name}_{label}_ms"] = (
                    statistics.median(s for i, s in samples if i >= 50) * 1000
                )
    return out


def _live_bench_stages() -> dict[str, float]:
    """The tick's numbers (ms) from the committed ``docs/bench-live.md`` (an idle machine):
    the tick and tick-plus-depsgraph medians and p99, the solve and channels stages."""
    text = LIVE_BENCH.read_text()
    numbers = {}
    for key, row in (("tick", r"\| tick \("), ("both", r"\| tick \+ depsgraph")):
        match = re.search(row + r"[^|]*\| ([\d.]+) \| ([\d.]+) \| ([\d.]+)", text)
        numbers[f"{key}_median"], numbers[f"{key}_p99"] = float(match[1]), float(match[3])
    for stage in ("solve", "channels_and_write"):
        numbers[stage] = float(re.search(rf"{stage} ([\d.]+)", text)[1])
    return numbers


def paths_section(paths: dict, repeats: int) -> list[str]:
    """The doc's section on the two paths at one frame, and the tick the batch path
    would give (the committed live bench's stages scaled by the measured ratios)."""
    tick = _live_bench_stages()
    ratio = paths["tables_batch_ms"] / paths["tables_live_ms"]
    channel_ratio = paths["tables_channels_ms"] / paths["tables_channels_one_ms"]
    # channels_and_write holds the pose write too: only the conversion's part scales. Its
    # idle-machine share: the conversion measured here, times the idle solve stage over
    # the float solve measured here (how much slower this machine runs now).
    load = tick["solve"] / paths["tables_live_ms"]
    channel_part = min(paths["tables_channels_one_ms"] * load, tick["channels_and_write"])
    extra = tick["solve"] * (ratio - 1.0) + channel_part * (channel_ratio - 1.0)
    rows = [
        f"| {label} | {paths[f'{key}_{a}_ms']:.3f} ms | {paths[f'{key}_{b}_ms']:.3f} ms | "
        f"{paths[f'{key}_{b}_ms'] / paths[f'{key}_{a}_ms']:.2f} |"
        for label, key, a, b in (
            ("solve, tables", "tables", "live", "batch"),
            ("solve, naive", "naive", "live", "batch"),
            ("rig channels (Lucy, IK target)", "tables", "channels_one", "channels"),
        )
    ]
    return [
        PATHS_HEADING,
        "",
        f"One process, the bench's take, frames 50-599 each solved alone, {repeats} "
        "repetitions; the float path and the batch path alternated frame by frame (which "
        "goes first alternating by repetition). Medians over all frames and repetitions.",
        "",
        "| one frame | float path | batch path, N = 1 | batch / float |",
        "|---|---|---|---|",
        *rows,
        "",
        "The tick with the batch path instead (the committed `docs/bench-live.md`, an idle "
        f"machine: tick median {tick['tick_median']:.3f} ms, tick + depsgraph median "
        f"{tick['both_median']:.3f} ms, p99 {tick['both_p99']:.3f} ms, solve stage "
        f"{tick['solve']:.3f} ms), its solve stage scaled by {ratio:.2f} and the channel "
        f"conversion by {channel_ratio:.2f}: +{extra:.3f} ms, so a tick median of about "
        f"{tick['tick_median'] + extra:.2f} ms (target under 0.8), tick + depsgraph about "
        f"{tick['both_median'] + extra:.2f} ms (target under 1.5) and p99 about "
        f"{tick['both_p99'] + extra:.2f} ms (target under 3). "
        + (
            "The batch path at one frame misses the targets: the float path stays."
            if tick["tick_median"] + extra >= 0.8 or tick["both_median"] + extra >= 1.5
            else "The batch path at one frame meets the targets."
        ),
        "",
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, help="git revision to compare")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-solver.md"))
    parser.add_argument(
        "--paths-only", action="store_true", help="only the float and batch paths at N = 1"
    )
    parser.add_argument("--repeats", type=int, default=20, help="repetitions of the paths")
    args = parser.parse_args()
    paths = compare_paths(args.repeats)
    print(json.dumps(paths), flush=True)
    out = Path(args.out)
    old_text = out.read_text() if out.exists() else ""
    revisions = old_text.split(PATHS_HEADING)[0].rstrip("\n").splitlines()
    if not args.paths_only:
        revisions = compare_revisions(args)
    text = "\n".join([*revisions, "", *paths_section(paths, args.repeats)])
    out.write_text(text)
    print(text)
    return 0


def compare_revisions(args) -> list[str]:
    """The doc's first part: this checkout beside ``args.baseline`` (see the module)."""
    work = Path(tempfile.mkdtemp(prefix="lucy-bench-solver-"))
    tree = work / "baseline"
    subprocess.run(
        ["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tree), args.baseline],
        check=True,
    )
    try:
        link_parent = work / "path"
        link_parent.mkdir()
        (link_parent / "lucy_live").symlink_to(tree, target_is_directory=True)
        rounds: dict[str, list[dict]] = {"old": [], "new": []}
        for i in range(args.rounds):
            rounds["old"].append(run_probe(link_parent))
            rounds["new"].append(run_probe(None))
            print(f"round {i + 1}: old {rounds['old'][-1]}, new {rounds['new'][-1]}", flush=True)
    finally:
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False
        )
    assert str(link_parent) in rounds["old"][0]["package"], rounds["old"][0]["package"]
    assert str(REPO) in rounds["new"][0]["package"], rounds["new"][0]["package"]
    head = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    rows = []
    for key, label, unit in (
        ("tables_frame_ms", "one live frame, tables", "ms"),
        ("naive_frame_ms", "one live frame, naive", "ms"),
        ("tables_take_s", "18,000 frames at once, tables", "s"),
        ("naive_take_s", "18,000 frames at once, naive", "s"),
    ):
        old = statistics.median(r[key] for r in rounds["old"])
        new = statistics.median(r[key] for r in rounds["new"])
        rows.append(f"| {label} | {old:.3f} {unit} | {new:.3f} {unit} | {new / old:.2f} |")
    return [
        "# Solver speed: this revision beside an earlier one (`--baseline`)",
        "",
        "Generated by `bench/solver.py` (do not edit by hand). Each revision in its own "
        "subprocess, rounds alternating old and new; medians over "
        f"{args.rounds} rounds of each round's figure. Old: `{args.baseline}`; new: "
        f"`{head}` (plus any uncommitted change). Take: `sim://calisthenics?height=1.7&"
        "seed=1` at 60 Hz; a live frame is the median over frames 50-599 solved one at a "
        "time, a take the best of 3.",
        "",
        f"Machine: {platform.machine()}, Python {platform.python_version()}; a shared "
        "2-core build machine, so compare the columns, not the absolute numbers.",
        "",
        "| measure | old | new | new / old |",
        "|---|---|---|---|",
        *rows,
    ]


if __name__ == "__main__":
    raise SystemExit(main())
