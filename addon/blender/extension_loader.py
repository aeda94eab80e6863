"""Load a checkout of Lucy Live into the bpy module the way Blender loads an extension.

A user extension repository is created whose directory holds one entry, ``lucy_live``,
linking to the checkout; the extension is then enabled through Blender's own
``preferences.addon_enable``, which reads ``blender_manifest.toml``, installs the bundled
wheels and imports the package as ``bl_ext.<repo>.lucy_live``. Used by the ``lucy``
command and by the tests, so both run exactly the code a desktop Blender runs.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path
from types import ModuleType

EXTENSION_ID = "lucy_live"
DEFAULT_REPO_MODULE = "lucy_checkout"

CHECKOUT = Path(__file__).resolve().parents[2]
"""The repository root: the directory holding ``blender_manifest.toml``."""


def extension_module_name(repo_module: str = DEFAULT_REPO_MODULE) -> str:
    return f"bl_ext.{repo_module}.{EXTENSION_ID}"


def load_checkout_as_extension(
    checkout: Path = CHECKOUT, repo_module: str = DEFAULT_REPO_MODULE
) -> ModuleType:
    """Register ``checkout`` as a user extension repository, enable the extension and
    return its package module (``bl_ext.<repo_module>.lucy_live``). Idempotent."""
    import bpy

    module_name = extension_module_name(repo_module)
    if module_name in sys.modules and module_name in bpy.context.preferences.addons:
        return sys.modules[module_name]
    if not (checkout / "blender_manifest.toml").is_file():
        raise FileNotFoundError(f"{checkout}: no blender_manifest.toml, not a Lucy Live checkout")
    repos = bpy.context.preferences.extensions.repos
    repo = next((r for r in repos if r.module == repo_module), None)
    if repo is None:
        repo_dir = Path(tempfile.mkdtemp(prefix="lucy-extension-repo-"))
        # rmtree removes the link, never the checkout it points to
        atexit.register(shutil.rmtree, repo_dir, ignore_errors=True)
        os.symlink(checkout, repo_dir / EXTENSION_ID, target_is_directory=True)
        repo = repos.new(
            name="Lucy Live checkout",
            module=repo_module,
            custom_directory=str(repo_dir),
            source="USER",
        )
    result = bpy.ops.preferences.addon_enable(module=module_name)
    if "FINISHED" not in result or module_name not in sys.modules:
        raise RuntimeError(f"Blender could not enable the extension {module_name} ({result})")
    return sys.modules[module_name]
