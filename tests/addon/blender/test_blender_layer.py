"""The Blender adapters stand below the commands and the UI, and the rig's names are
written once (checked on the source, without Blender)."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
SOURCE_FOLDERS = ("addon", "rigs", "bench", "common", "bridge")


def _imported_modules(path: Path) -> set[str]:
    """Dotted names ``path`` imports, relative ones resolved against its package."""
    package = list(path.relative_to(REPO).with_suffix("").parts)[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            found.add(".".join([*base, node.module] if node.module else base))
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def test_the_blender_adapters_import_nothing_above_them():
    above = ("addon.commands", "addon.cli", "addon.ui", "addon.registration", "addon.bake")
    for path in sorted((REPO / "addon" / "blender").rglob("*.py")):
        bad = {m for m in _imported_modules(path) if m.startswith(above)}
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}"


def test_the_ik_fk_property_is_named_once():
    definitions, literals = [], []
    for folder in SOURCE_FOLDERS:
        for path in sorted((REPO / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                targets = node.targets if isinstance(node, ast.Assign) else []
                if isinstance(node, ast.AnnAssign):
                    targets = [node.target]
                if any(getattr(t, "id", None) == "IK_FK_PROPERTY" for t in targets):
                    definitions.append(path.relative_to(REPO).as_posix())
                if isinstance(node, ast.Constant) and node.value == "ik_fk":
                    literals.append(path.relative_to(REPO).as_posix())
    assert definitions == ["rigs/lucy_layout.py"]
    assert literals == ["rigs/lucy_layout.py"]
