"""Validate the manifest and build the installable extension zip with Blender's own tool.

The ``bl_pkg`` add-on ships inside the bpy module; its ``cli/blender_ext.py`` runs with
plain Python, so this needs no Blender process:

    python tools/extension.py validate
    python tools/extension.py build --out-dir dist
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def blender_ext_script() -> Path:
    """Path of ``bl_pkg/cli/blender_ext.py`` inside the installed bpy module."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("bpy is not installed in this Python; run `make setup` first")
    bpy_dir = Path(next(iter(spec.submodule_search_locations)))
    found = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SystemExit(f"{bpy_dir}: no scripts/addons_core/bl_pkg/cli/blender_ext.py in bpy")
    return found[-1]


def run_blender_ext(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(blender_ext_script()), *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("validate", help="validate blender_manifest.toml and the package files")
    build = sub.add_parser("build", help="build the extension zip")
    build.add_argument("--out-dir", type=Path, default=REPO / "dist")
    args = parser.parse_args(argv)
    if args.command == "validate":
        result = run_blender_ext("validate", str(REPO))
    else:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        result = run_blender_ext(
            "build", "--source-dir", str(REPO), "--output-dir", str(args.out_dir.resolve())
        )
    sys.stdout.write(result.stdout)
    sys.stderr.write(result.stderr)
    return result.returncode


if __name__ == "__main__":
    raise SystemExit(main())
