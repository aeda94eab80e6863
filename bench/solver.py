"""Solver speed, this checkout beside an earlier revision, side by side in one run.

Each revision runs in its own subprocess (two copies of one package cannot share a
process): the earlier one from a temporary ``git worktree`` imported as ``lucy_live``
ahead of the editable install. Rounds alternate old, new, old, new, ... so that machine
noise falls on both; the table gives the median over rounds of each round's median.

Measured on the bench's take (``sim://calisthenics?height=1.7&seed=1``, 60 Hz): one live
frame (frames 50-599 of the take, each solved alone, in order) for the tables solver and
the naive baseline, and an 18,000-frame take solved at once (best of 3 per round).

    .venv/bin/python bench/solver.py [--baseline REV] [--rounds 5]

Results go to ``docs/bench-solver.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, help="git revision to compare")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-solver.md"))
    args = parser.parse_args()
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
    text = "\n".join(
        [
            "# Solver speed: this revision beside the one before the solver package",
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
            "",
        ]
    )
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
