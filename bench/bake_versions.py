"""Benchmark: the hour take's peak memory in ``lucy bake``, on each Blender of ``make test``.

For each Blender venv there is (``.venv-blender45``: 4.5 LTS, ``.venv``: 5.0,
``.venv-blender53``: 5.3), on the same recorded take (``--seconds``, one hour by default):

- the whole ``lucy bake`` command (build Lucy, bake FK at 30 fps, check, save), and the
  same with ``--no-check``, each a fresh process: wall time and peak resident memory
  (``getrusage(RUSAGE_CHILDREN)``, as ``bench/bake.py`` measures it);
- the stages in one fresh process (``bench/bake.py``'s ``STAGES``): peak resident memory
  with Lucy built, after the bake, after ``commands.save_blend``.

The save is Blender's public ``bpy.ops.wm.save_as_mainfile``, which evaluates the view
layer around the operator: after a bake, the depsgraph's copy of the new action (every
key a second time). The bake check evaluates the scene too, so ``lucy bake`` pays that
copy with or without the save's evaluation; ``--no-check`` pays it at the save.

Writes ``docs/bench-bake-versions.md``. Run: ``.venv/bin/python bench/bake_versions.py``
(``--only 5.3`` for one Blender, ``--takes DIR`` to keep the take for the next run).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
VENVS = {
    "4.5": REPO / ".venv-blender45" / "bin" / "python",
    "5.0": REPO / ".venv" / "bin" / "python",
    "5.3": REPO / ".venv-blender53" / "bin" / "python",
}
GIB = 2**30


def _bake_bench():
    spec = importlib.util.spec_from_file_location("bench_bake", REPO / "bench" / "bake.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _json_line(python: Path, *args: str) -> dict:
    done = subprocess.run(
        [str(python), *args], capture_output=True, text=True, check=False, cwd=REPO
    )
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 and not lines:
        raise RuntimeError(f"{python} {args[:2]} failed: {done.stderr[-2000:]}")
    return json.loads(lines[-1])


def measure(python: Path, take: Path, work: Path, bench) -> dict:
    """One Blender: its version, the two ``lucy bake`` processes and the stages."""
    version = (
        subprocess.run(
            [
                str(python),
                "-c",
                "import bpy, platform; "
                "print(bpy.app.version_string, '|', platform.python_version())",
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        .stdout.strip()
        .splitlines()[-1]
    )
    command = [str(python), "-m", "lucy_live.addon.cli", "bake", str(take), "--target", "fk"]
    command += ["--fps", "30", "--start-frame", "1", "--out"]
    result = {"version": version}
    for key, extra in (("checked", []), ("no_check", ["--no-check"])):
        out = work / f"{key}.blend"
        run = _json_line(python, "-c", bench.MEASURE, *command, str(out), *extra)
        if run["rc"] != 0:
            raise RuntimeError(f"lucy bake ({key}) failed: {run['tail']}")
        result[key] = run
        out.unlink(missing_ok=True)  # an hour's bake is about 1.5 GB of .blend
        print(f"  lucy bake ({key}): {run['wall_s']:.1f} s, {run['peak_bytes'] / GIB:.2f} GiB")
    stages = work / "stages.blend"
    result["stages"] = _json_line(python, "-c", bench.STAGES, str(REPO), str(take), str(stages))
    stages.unlink(missing_ok=True)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3600.0, help="take length (s)")
    parser.add_argument("--only", choices=sorted(VENVS), action="append")
    parser.add_argument("--takes", type=Path, help="keep (and reuse) the recorded take here")
    parser.add_argument("--work", type=Path, help="scratch folder for the .blend files")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "bench-bake-versions.md")
    args = parser.parse_args(argv)
    bench = _bake_bench()
    work = args.work or Path(tempfile.mkdtemp(prefix="lucy-bench-bake-versions-"))
    work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("BLENDER_USER_RESOURCES", str(work / "blender-user"))
    takes = args.takes or work
    takes.mkdir(parents=True, exist_ok=True)
    take = bench.take_of(takes, args.seconds)
    results = {}
    for name, python in VENVS.items():
        if args.only and name not in args.only:
            continue
        if not python.exists():
            print(f"Blender {name}: {python} missing (make setup), skipped")
            continue
        print(f"Blender {name}:", flush=True)
        results[name] = measure(python, take, work, bench)
    lines = [
        "# Bake memory on each Blender",
        "",
        f"Made by `bench/bake_versions.py` on {time.strftime('%Y-%m-%d')}: "
        f"{platform.machine()}, {os.cpu_count()} CPUs. Take: `sim://calisthenics` (1.70 m "
        f"performer), {args.seconds:g} s recorded by the bridge, baked FK at 30 fps onto "
        "Lucy's full rig. Peak resident memory in GiB; each `lucy bake` a fresh process, "
        "one run each.",
        "",
        "| Blender (Python) | `lucy bake` | wall (s) | `--no-check` | wall (s) "
        "| stages: Lucy built / baked / saved |",
        "|---|---|---|---|---|---|",
    ]
    for r in results.values():
        blender, python_version = (part.strip() for part in r["version"].split("|"))
        s = r["stages"]
        lines.append(
            f"| {blender} ({python_version}) | **{r['checked']['peak_bytes'] / GIB:.2f}** | "
            f"{r['checked']['wall_s']:.1f} | {r['no_check']['peak_bytes'] / GIB:.2f} | "
            f"{r['no_check']['wall_s']:.1f} | {s['rig'] / GIB:.2f} / {s['baked'] / GIB:.2f}"
            f" / {s['saved'] / GIB:.2f} |"
        )
    lines += [
        "",
        "The save is Blender's public `bpy.ops.wm.save_as_mainfile`: `bpy.ops` evaluates the "
        "view layer around every operator, and after a bake that evaluation makes the "
        "depsgraph's copy of the new action, every key a second time (stages: *saved* "
        "against *baked*). No public way saves without it on these versions: "
        "`bpy.data.libraries.write` copies every datablock into its partial-write context "
        "(the same second copy) and drops the interface and the file's active scene; the "
        "operator called without the evaluation went through Blender's private "
        "`_bpy.ops.call`, gone in 5.3. The bake check (`lucy bake` without `--no-check`) "
        "evaluates the scene at 8 frames, which makes that copy anyway: the checked bake's "
        "peak is the same with either save.",
        "",
    ]
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
