"""The layers stay apart (the brief's "How to work"), checked on the import graph.

- ``addon/core`` never imports ``bpy``, ``mathutils`` or ``bmesh``;
- ``addon/program`` (the render node's pieces without Blender) imports neither Blender
  nor the add-on's Blender side (``addon/blender``, ``addon/ui``, ``commands``, ``cli``);
- ``bridge/`` never imports the add-on (``addon/``, ``rigs/``);
- ``common/``, the layer below both programs, imports neither of them, nor ``rigs/``
  nor Blender; both programs import it;
- no two modules of ``addon/core`` import each other, directly or round a longer circle;
- no module of the project (shipped, tests, bench, tools) reads another object's
  private field (``x._name``);
- ``addon/program`` (the render node's outputs) never imports Blender, and imports only
  ``common/`` of the project;
- an optional extra's library (``NDIlib``, ``opentimelineio``) is imported inside
  functions only, so no module needs it to import.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BLENDER_MODULES = {"bpy", "mathutils", "bmesh"}
OPTIONAL_LIBRARIES = {"NDIlib", "opentimelineio"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["lucy_live", *parts])


def module_imports(path: Path) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, node.module] if node.module else base)
            found.add(module)
            # ``from . import x`` imports the module x itself.
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def python_sources(folder: str) -> list[Path]:
    return sorted((REPO / folder).rglob("*.py"))


def _import_graph(folder: str) -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in python_sources(folder)}
    return {name: module_imports(path) & set(modules) - {name} for name, path in modules.items()}


def test_core_never_imports_blender():
    for path in python_sources("addon/core"):
        roots = {name.split(".")[0] for name in module_imports(path)}
        assert not roots & BLENDER_MODULES, f"{path.relative_to(REPO)} imports {roots}"


def test_program_pieces_never_import_blender_or_its_adapters():
    above = ("lucy_live.addon.blender", "lucy_live.addon.ui", "lucy_live.addon.commands")
    above += ("lucy_live.addon.cli", "lucy_live.addon.registration", "lucy_live.rigs")
    for path in python_sources("addon/program"):
        bad = {
            name
            for name in module_imports(path)
            if name.startswith(above) or name.split(".")[0] in BLENDER_MODULES
        }
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}"


def test_bridge_never_imports_the_addon():
    for path in python_sources("bridge"):
        bad = {
            name
            for name in module_imports(path)
            if name.startswith(("lucy_live.addon", "lucy_live.rigs")) or name in BLENDER_MODULES
        }
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}"


def test_common_imports_neither_program():
    for path in python_sources("common"):
        bad = {
            name
            for name in module_imports(path)
            if name.startswith(("lucy_live.addon", "lucy_live.bridge", "lucy_live.rigs"))
            or name.split(".")[0] in BLENDER_MODULES
        }
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}"


def test_both_programs_stand_on_common():
    for program in ("bridge", "addon"):
        users = [
            p
            for p in python_sources(program)
            if any(n.startswith("lucy_live.common") for n in module_imports(p))
        ]
        assert users, f"nothing in {program}/ imports lucy_live.common"


def test_nothing_but_the_packages_sits_at_the_root():
    # The shared layer is a package, not loose modules beside the extension's __init__.py.
    loose = sorted(p.name for p in REPO.glob("*.py") if p.name != "__init__.py")
    assert loose == [], f"modules at the repository root: {loose}"


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan)."""
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return groups


def test_circle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _circles(graph) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set()}) == []


def test_no_two_common_modules_import_each_other():
    assert _circles(_import_graph("common")) == []


def test_no_two_core_modules_import_each_other():
    # A package importing its own submodules (solver/__init__ -> solver.plan) is not a
    # circle unless the submodule imports the package back; the graph sees both.
    assert _circles(_import_graph("addon/core")) == []


# Underscored names that are a library's public interface: a named tuple's methods, and
# os._exit (leave without running exit handlers: the NDI helpers' threads never join).
PUBLIC_UNDERSCORED = {"_replace", "_asdict", "_fields", "_make", "_exit"}
# Every folder of the project's own Python: the shipped packages, and the tests, bench
# and tools that use them through their public interface as a user's code would.
PROJECT_FOLDERS = ("addon", "bridge", "common", "rigs", "tests", "bench", "tools", "quality")


def _private_reads(source: str, name: str) -> list[str]:
    """Where ``source`` (the text of the file ``name``) reads another object's private
    field (``x._name``; ``self`` and ``cls`` are the object's own), or imports a
    module's private name (``from x import _name``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            found += [
                f"{name} line {node.lineno} imports {alias.name} from {node.module}"
                for alias in node.names
                if alias.name.startswith("_") and not alias.name.startswith("__")
            ]
            continue
        if not isinstance(node, ast.Attribute) or not node.attr.startswith("_"):
            continue
        if node.attr.startswith("__") or node.attr in PUBLIC_UNDERSCORED:
            continue
        base = node.value
        if not (isinstance(base, ast.Name) and base.id in ("self", "cls")):
            found.append(f"{name} line {node.lineno} reads .{node.attr}")
    return found


def test_no_module_reads_a_private_field_of_another_object():
    paths = [p for folder in PROJECT_FOLDERS for p in python_sources(folder)]
    assert len(paths) > 300  # the whole project, not an empty folder list
    reads = [
        read
        for path in paths
        for read in _private_reads(path.read_text(encoding="utf-8"), str(path.relative_to(REPO)))
    ]
    assert reads == []


def test_the_private_field_finder_sees_a_read_but_not_the_objects_own():
    source = (
        "from __future__ import annotations\nfrom .bake import _samples, plan\n"
        "def f(parser, row):\n    parser._buffer.clear()\n    row._replace(a=1)\n"
        "    return self._x\n"
    )
    assert _private_reads(source, "sample.py") == [
        "sample.py line 2 imports _samples from bake",
        "sample.py line 4 reads ._buffer",
    ]


def test_program_outputs_stand_on_common_alone():
    # The outputs (NDI) need nothing of the add-on; the control channel, which carries
    # the core's tables and profiles, is held by test_program_pieces_never_import_...
    outputs = [p for p in python_sources("addon/program") if p.name == "ndi.py"]
    assert outputs, "addon/program/ndi.py not found"
    for path in outputs:
        bad = {
            name
            for name in module_imports(path)
            if name.split(".")[0] in BLENDER_MODULES
            or (
                name.startswith("lucy_live.")
                and not name.startswith(("lucy_live.common", "lucy_live.addon.program"))
            )
        }
        assert not bad, f"{path.relative_to(REPO)} imports {sorted(bad)}"


def _module_level_imports(tree: ast.Module) -> set[str]:
    """Root names of the imports in ``tree`` outside any function body."""
    found = set()

    def visit(node, in_function):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            in_function = True
        elif not in_function and isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif not in_function and isinstance(node, ast.ImportFrom) and not node.level:
            found.add(node.module.split(".")[0])
        for child in ast.iter_child_nodes(node):
            visit(child, in_function)

    visit(tree, False)
    return found


def test_the_module_level_import_finder_sees_through_blocks_but_not_functions():
    source = "import a\ntry:\n    import b.c\nexcept ImportError:\n    pass\n"
    source += "def f():\n    import d\nclass K:\n    from e import x\n"
    assert _module_level_imports(ast.parse(source)) == {"a", "b", "e"}


def test_optional_libraries_are_imported_inside_functions_only():
    offenders = [
        f"{path.relative_to(REPO)} imports {sorted(found)} at module level"
        for folder in ("addon", "bridge", "common")
        for path in python_sources(folder)
        if (found := _module_level_imports(ast.parse(path.read_text("utf-8")))) & OPTIONAL_LIBRARIES
    ]
    assert offenders == []
