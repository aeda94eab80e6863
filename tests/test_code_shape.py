"""The shape of the code that docs/architecture.md promises, checked on the source.

- no function or method in ``addon/``, ``bridge/`` or ``common/`` is over
  :data:`MAX_FUNCTION_LINES` lines (a longer one is split by stage, each stage named);
- the Blender adapters (``addon/blender``) never import the layers above them: the
  commands, the ``lucy`` command line, the UI and its registration;
- Lucy's IK/FK switch property is named once, with her rig's names.
"""

from __future__ import annotations

import ast

from .test_layering import REPO, module_imports, python_sources

MAX_FUNCTION_LINES = 120
ABOVE_THE_ADAPTERS = tuple(
    f"lucy_live.addon.{layer}" for layer in ("commands", "cli", "ui", "registration")
)


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """(name, lines) of every function in ``source`` longer than ``limit`` lines, its
    decorators and docstring included."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            lines = node.end_lineno - first + 1
            if lines > limit:
                found.append((node.name, lines))
    return found


def test_the_length_check_finds_a_long_function():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    assert long_functions(f"def long():\n{body}\n") == [("long", MAX_FUNCTION_LINES + 1)]
    assert long_functions(f"def short():\n{body[: body.rindex(chr(10))]}\n") == []


def test_no_function_is_over_the_limit():
    offenders = [
        f"{path.relative_to(REPO)}: {name} ({lines} lines)"
        for folder in ("addon", "bridge", "common")
        for path in python_sources(folder)
        for name, lines in long_functions(path.read_text(encoding="utf-8"))
    ]
    assert offenders == [], f"split these by stage (limit {MAX_FUNCTION_LINES} lines)"


def test_blender_adapters_never_import_the_layers_above():
    offenders = [
        f"{path.relative_to(REPO)} imports {module}"
        for path in python_sources("addon/blender")
        for module in sorted(module_imports(path))
        if module.startswith(ABOVE_THE_ADAPTERS)
    ]
    assert offenders == []


def test_the_ik_fk_property_is_named_once():
    definitions, literals = [], []
    for folder in ("addon", "rigs", "bench", "common", "bridge"):
        for path in python_sources(folder):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                targets = node.targets if isinstance(node, ast.Assign) else []
                if isinstance(node, ast.AnnAssign):
                    targets = [node.target]
                if any(getattr(t, "id", None) == "IK_FK_PROPERTY" for t in targets):
                    definitions.append(path.relative_to(REPO).as_posix())
                if isinstance(node, ast.Constant) and node.value == "ik_fk":
                    literals.append(path.relative_to(REPO).as_posix())
    assert definitions == ["rigs/lucy_layout.py"]
    assert literals == ["rigs/lucy_layout.py"]
