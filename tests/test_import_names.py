"""The one-import-name check itself, on made-up module tables (it must be able to fail)."""

from __future__ import annotations

import ast
from types import ModuleType

from .import_names import LAUNCHER_PACKAGES, REPO, modules_loaded_twice


def _module(name: str, file) -> ModuleType:
    module = ModuleType(name)
    module.__file__ = str(file)
    return module


def test_a_file_under_two_names_is_reported():
    take = REPO / "common" / "take.py"
    modules = {
        "lucy_live.common.take": _module("lucy_live.common.take", take),
        "common.take": _module("common.take", take),
        "lucy_live.common.wire": _module("lucy_live.common.wire", REPO / "common" / "wire.py"),
        "json": _module("json", "/usr/lib/python3.11/json/__init__.py"),
        # an installed package inside a venv in the checkout is not the project's
        "py.path": _module("py.path", REPO / ".venv-blender45/lib/site-packages/_pytest/p.py"),
        "_pytest.path": _module(
            "_pytest.path", REPO / ".venv-blender45/lib/site-packages/_pytest/p.py"
        ),
    }
    assert modules_loaded_twice(modules) == {take: ["common.take", "lucy_live.common.take"]}


def test_one_name_each_passes_and_launcher_packages_are_allowed():
    root = REPO / "__init__.py"
    modules = {
        "lucy_live": _module("lucy_live", root),
        "bl_ext.repo.lucy_live": _module("bl_ext.repo.lucy_live", root),
        "lucy_live.common.take": _module("lucy_live.common.take", REPO / "common" / "take.py"),
    }
    assert modules_loaded_twice(modules) == {}


def test_launcher_packages_define_no_class_and_no_state():
    """The launcher's packages may run twice only because they hold nothing."""
    for path in LAUNCHER_PACKAGES:
        tree = ast.parse(path.read_text())
        for node in tree.body:
            assert isinstance(node, ast.Expr | ast.FunctionDef | ast.ImportFrom), (
                f"{path.relative_to(REPO)} line {node.lineno}: only a docstring, functions and "
                "imports may sit in a package the launcher imports"
            )
