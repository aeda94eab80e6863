"""Production rigs (issue 22): each done criterion measured on real third-party rigs.

For every rig of ``tests/real_rigs.py`` (a fetched VRM 0.x character and Blender's own
generated Rigify rig; a rig whose file is absent is listed as such) and each Blender
(``.venv``: 5.0, ``.venv-blender45``: 4.5 LTS, each a subprocess of this script), two
real CMU takes (claps 14_17, walk 16_15; ``../shared/data/mocap``) are recorded by
``lucy-bridge record`` and baked by ``lucy bake`` three ways: the default target (the
product path as a user runs it), ``--target fk``, and the naive baseline (``--method
naive --target fk``). Each criterion's number is read from Blender's evaluated pose and
mesh (``tests/real_rigs.measure``) and written beside its goal.

Writes ``docs/production-rigs.md``. Run: ``make bench`` or
``.venv/bin/python bench/production_rigs.py`` (``--only 5.0`` for one Blender).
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
OUT = REPO / "docs" / "production-rigs.md"
BLENDERS = {
    "5.0": REPO / ".venv" / "bin" / "python",
    "4.5": REPO / ".venv-blender45" / "bin" / "python",
}
VARIANTS = {
    "default": (),
    "fk": ("--target", "fk"),
    "naive": ("--method", "naive", "--target", "fk"),
}
CRITERIA = (
    ("clap_gap", "clap", "palm gap at the claps / height", "< 0.06"),
    ("knees_forward", "both", "frames with knees forward", "> 95%"),
    ("elbows_agree", "both", "bent-elbow frames bending the performer's way", "> 95%"),
    ("foot_slide", "walk", "planted-foot slide per frame (30 fps) / height", "< 0.01"),
    ("mesh_below_floor", "both", "mesh below the floor (m)", "< 0.01"),
    ("keyed_on_controls", "both", "keyed on the rig's controls", "yes"),
    ("palm_travel", "both", "the palms move: largest travel from frame 1 / height", "> 0.05"),
)


def measure_here(out_json: Path) -> None:
    """In this Blender (``bpy`` imported here): every rig, take and variant, to JSON."""
    import bpy

    sys.path.insert(0, str(REPO))
    from lucy_live.addon import take_io
    from lucy_live.bridge import performers
    from tests import real_rigs as rr

    mocap = REPO.parent / "shared" / "data" / "mocap"
    results: dict = {"blender": bpy.app.version_string, "rigs": {}}
    work = Path(tempfile.mkdtemp(prefix="lucy-production-rigs-"))
    clips = {"clap": mocap / rr.CLAP_CLIP, "walk": mocap / rr.WALK_CLIP}
    if not all(c.exists() for c in clips.values()):
        results["missing"] = f"CMU clips not found under {mocap} (needs ../shared)"
        out_json.write_text(json.dumps(results), encoding="utf-8")
        return
    takes = {k: rr.record_take(sys.executable, c, work / f"{k}.take") for k, c in clips.items()}
    for name, rig in rr.RIGS.items():
        reason = rr.missing_reason(rig)
        if reason is not None:
            results["rigs"][name] = {"missing": reason}
            continue
        blend = work / f"{name}.blend"
        arm_name = rr.save_blend(bpy, rig, blend)
        entry: dict = {"what": rig.what}
        for variant, extra in VARIANTS.items():
            entry[variant] = {}
            for take_name, take in takes.items():
                truth_at = rr.truth_for(performers, take_io, clips[take_name], take)
                started = time.perf_counter()
                result = rr.bake_and_measure(
                    bpy, sys.executable, rig, arm_name, blend, take,
                    work / f"{name}_{variant}_{take_name}.blend", truth_at, *extra,
                )  # fmt: skip
                result["seconds"] = time.perf_counter() - started
                print(
                    f"{bpy.app.version_string} {name} {variant} {take_name}: "
                    f"{result['seconds']:.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
                entry[variant][take_name] = result
        results["rigs"][name] = entry
    out_json.write_text(json.dumps(results), encoding="utf-8")


def _combined(per_take: dict, criterion: str, which: str):
    """The criterion over the takes it applies to (the worse), or a refusal's text."""
    takes = ("clap", "walk") if which == "both" else (which,)
    values = []
    for take in takes:
        result = per_take.get(take, {})
        if "refused" in result:
            return "refused"
        if "error" in result:
            return "error"
        if result.get(criterion) is not None:
            values.append(result[criterion])
    if not values:
        return None
    if criterion in ("knees_forward", "elbows_agree", "keyed_on_controls", "palm_travel"):
        return min(values)
    return max(values)


def _cell(value, criterion: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    if criterion == "keyed_on_controls":
        return "yes" if value else "no"
    if criterion in ("knees_forward", "elbows_agree"):
        return f"{value * 100:.0f}%"
    return f"{value:.3f}"


def _meets(value, goal: str) -> bool:
    if isinstance(value, bool):
        return value
    if not isinstance(value, float | int):
        return False
    number = float(goal[2:].rstrip("%")) / (100 if goal.endswith("%") else 1)
    return value > number if goal.startswith(">") else value < number


def write_doc(runs: dict[str, dict], commit: str) -> str:
    lines = [
        "# Production rigs: the done criteria of issue 22 on real rigs",
        "",
        "Written by `bench/production_rigs.py` (`make bench`) from commit "
        f"`{commit}` on {platform.platform()}. Each rig is baked by `lucy bake` as a user "
        "runs it (`--fps 30`), from two real CMU takes recorded by `lucy-bridge record`: "
        "claps (`cmu_daz/14_17`, first 8 s) and a walk (`cmu_daz/16_15`). Numbers are "
        "read from Blender's evaluated pose and mesh (`tests/real_rigs.py`); heights and "
        "floors from the skinned mesh at rest (Rigify: its authored bones), never from "
        "imported bone tails. **default** is the product path (the CLI's default target), "
        "**fk** `--target fk`, **naive** the naive baseline (`--method naive --target fk`). "
        "A bold number misses its goal; `refused` means the bake exited with an error.",
        "",
        "Where the rigs come from, their licences and what Blender's importers make of "
        "them: `tests/data/rigs/SOURCES.md`.",
        "",
        "How each number is read (the worse of the two takes where both apply):",
        "",
        "- palm gap: the largest distance between the palm centres (half way from the hand "
        "bone's head to the middle finger's base) at the performer's own clap frames (its "
        "palms under 5 cm apart), over the character's height;",
        "- knees forward: frames in which both knee heads are in front of (or within 1% of "
        "the height behind) the hip-ankle line, in the facing frame of the character's own "
        "posed hips;",
        "- elbows: of the frames where the performer's and the character's elbows are both "
        "bent (more than 1% of height off the shoulder-wrist line), those where the two bend "
        "directions, each in its own body's facing frame, agree;",
        "- foot slide: the largest horizontal move of an ankle between two consecutive "
        "frames in which the performer's foot is planted, over the height;",
        "- mesh below the floor: the rest mesh's lowest vertex less the lowest evaluated "
        "vertex over every third frame (0 when it never goes lower);",
        "- keyed on the controls: Rigify's action keys only controls (no `DEF-`, `ORG-`, "
        "`MCH-`), `*_fk` or `*_ik` among them; n/a for a rig without controls;",
        "- the palms move: a rig whose keys do not reach its deform bones (Rigify keyed on "
        "`DEF-`) stays in its rest pose, and its other numbers are those of the rest pose.",
        "",
    ]
    for version, run in runs.items():
        lines += [f"## Blender {run.get('blender', version)}", ""]
        if "missing" in run:
            lines += [f"Not measured: {run['missing']}.", ""]
            continue
        for name, entry in run["rigs"].items():
            lines += [f"### {name}", ""]
            if "missing" in entry:
                lines += [f"Not measured: {entry['missing']}.", ""]
                continue
            lines += [entry["what"] + ".", ""]
            refused = entry["default"].get("clap", {}).get("refused")
            if refused:
                lines += [f"The default bake: `{refused}`", ""]
            lines += [
                "| criterion | goal | default | fk | naive |",
                "|---|---|---|---|---|",
            ]
            for criterion, which, meaning, goal in CRITERIA:
                cells = []
                for variant in VARIANTS:
                    value = _combined(entry[variant], criterion, which)
                    text = _cell(value, criterion)
                    missed = value is not None and text not in ("n/a",) and not _meets(value, goal)
                    cells.append(f"**{text}**" if missed and text != "refused" else text)
                lines.append(f"| {meaning} | {goal} | " + " | ".join(cells) + " |")
            height = entry["fk"].get("clap", {}).get("height")
            if height:
                lines += ["", f"Height used: {height:.3f} m."]
            lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measure", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--only", choices=sorted(BLENDERS), help="one Blender only")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.measure is not None:
        measure_here(args.measure)
        # Leave at once: Blender 4.5's own exit can hang after Python's finalisation
        # (see tests/conftest.py's pytest_unconfigure); the results are written.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    runs = {}
    for version, python in BLENDERS.items():
        if args.only and version != args.only:
            continue
        if not python.exists():
            runs[version] = {"missing": f"{python} not found (make setup)"}
            continue
        with tempfile.TemporaryDirectory() as tmp:
            out_json = Path(tmp) / "result.json"
            done = subprocess.run(
                [str(python), __file__, "--measure", str(out_json)],
                stdout=subprocess.DEVNULL,
                timeout=3600,
                check=False,
            )  # its progress (and any error) on this process's stderr
            if done.returncode != 0 or not out_json.exists():
                raise SystemExit(f"Blender {version} run failed (exit {done.returncode})")
            runs[version] = json.loads(out_json.read_text(encoding="utf-8"))
    commit = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    text = write_doc(runs, commit or "unknown")
    args.out.write_text(text + "\n", encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
