"""The quality metrics live outside the shipped extension (``/quality/`` is excluded in
``blender_manifest.toml``; tests/test_extension_package.py checks the zip): so nothing the
extension ships may import them, and they import no Blender module."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# What the extension's zip holds of the Python sources (the manifest excludes the rest).
SHIPPED = ("__init__.py", "addon", "bridge", "common", "rigs")
BLENDER_MODULES = ("bpy", "mathutils", "bmesh")


def _absolute_imports(source: str, package: list[str]) -> set[str]:
    """Every module name ``source`` (a module of ``package``, e.g. ``["lucy_live",
    "addon"]``) imports, relative imports resolved."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, node.module] if node.module else base)
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)  # from . import x
    return found


def _imports_of(path: Path) -> set[str]:
    """What the repository's file ``path`` imports (the root is the package lucy_live)."""
    package = ["lucy_live", *path.relative_to(REPO).parent.parts]
    return _absolute_imports(path.read_text(encoding="utf-8"), package)


def _shipped_sources() -> list[Path]:
    return sorted(
        path
        for entry in SHIPPED
        for path in ([REPO / entry] if entry.endswith(".py") else (REPO / entry).rglob("*.py"))
    )


def test_the_resolver_sees_the_quality_package_imported_relatively():
    # a module of addon/core/solver/ reaches the root in four dots
    solver = ["lucy_live", "addon", "core", "solver"]
    assert "lucy_live.quality.metrics" in _absolute_imports(
        "from ....quality import metrics", solver
    )
    assert "lucy_live.quality" in _absolute_imports("from .... import quality", solver)
    assert "lucy_live.quality" not in _absolute_imports("from ...quality import x", solver)


def test_nothing_the_extension_ships_imports_the_quality_package():
    sources = _shipped_sources()
    assert len(sources) > 50  # the walk found the extension's modules
    for path in sources:
        bad = sorted(n for n in _imports_of(path) if n.startswith("lucy_live.quality"))
        assert not bad, f"{path.relative_to(REPO)} imports {bad}: not in the extension's zip"


def test_the_metrics_import_no_blender_module():
    for path in sorted((REPO / "quality").rglob("*.py")):
        roots = {name.split(".")[0] for name in _imports_of(path)}
        assert not roots & set(BLENDER_MODULES), f"{path.relative_to(REPO)} imports {roots}"
    # ... nor through another module: a fresh process imports them without loading bpy
    probe = (
        "import sys, lucy_live.quality.metrics; "
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {BLENDER_MODULES!r}))"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True
    )
    assert result.stdout.strip() == "[]", result.stdout + result.stderr
