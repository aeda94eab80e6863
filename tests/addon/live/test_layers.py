"""The receive side stays below Blender: no module of ``addon/live`` imports bpy,
mathutils or bmesh, and importing the package loads none of them."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import lucy_live.addon.live as live

BLENDER_MODULES = {"bpy", "mathutils", "bmesh"}
PACKAGE = Path(live.__file__).parent


def imported_names(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_no_module_imports_blender():
    files = sorted(PACKAGE.glob("*.py"))
    assert len(files) >= 5
    for path in files:
        assert not imported_names(path) & BLENDER_MODULES, path


def test_importing_the_package_loads_no_blender_module():
    code = (
        "import sys, lucy_live.addon.live\n"
        f"print(sorted(m for m in {sorted(BLENDER_MODULES)!r} if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert result.stdout.strip() == "[]", result.stderr
