"""One import name per module: find project files loaded under more than one name.

A module imported twice under two names (``common.take`` and ``lucy_live.common.take``,
or ``lucy_live.addon.core.ik`` and Blender's ``bl_ext.<repo>.lucy_live.addon.core.ik``) is
two copies: an ``isinstance`` or an ``except`` across them fails silently. The pure tests
import the project as ``lucy_live``; the Blender-side tests reach it only through the
extension Blender loaded (``bl_ext.<repo>.lucy_live``), so ``make test`` runs the two sides
in separate processes and ``tests/conftest.py`` checks each at its end.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[1]

# The launcher's packages: a Blender-side process imports ``lucy_live.addon.blender.
# extension_loader`` (the ``lucy`` command and the tests need it to ask Blender to load
# the extension), which runs these three package files under ``lucy_live`` before Blender
# runs them again as the extension. They define no class and hold no state (a test in
# tests/test_import_names.py holds them to that), so the second copy is harmless.
LAUNCHER_PACKAGES = frozenset(
    REPO / relative
    for relative in ("__init__.py", "addon/__init__.py", "addon/blender/__init__.py")
)


def project_file(module: ModuleType, repo: Path = REPO) -> Path | None:
    """The project source file a module was loaded from, or None (not ours, or no file)."""
    name = getattr(module, "__file__", None)
    if not name:
        return None
    path = Path(name).resolve()  # Blender loads the extension through a symlink
    inside = path.relative_to(repo).parts if repo in path.parents else None
    if inside is None or any(p.startswith(".venv") or p == "site-packages" for p in inside):
        return None  # not ours: outside the checkout, or an installed package in a venv
    return path


def modules_loaded_twice(
    modules: Mapping[str, ModuleType], repo: Path = REPO, allowed=LAUNCHER_PACKAGES
) -> dict[Path, list[str]]:
    """Project files loaded under two or more module names: file -> sorted names."""
    names = defaultdict(set)
    for name, module in list(modules.items()):
        path = project_file(module, repo)
        if path is not None:
            names[path].add(name)
    return {
        path: sorted(found)
        for path, found in names.items()
        if len(found) > 1 and path not in allowed
    }
