"""Run this copy of the bridge in its own process, from a checkout or an installed extension.

Blender 4.2+ installs an extension's bundled wheels (pyserial here) into the user
extensions directory's ``.local`` prefix, ``<extensions>/.local/lib/pythonX.Y/
site-packages``, and puts that directory on ``sys.path`` of the Blender process when the
extension is enabled; the extension itself lives at ``<extensions>/<repo>/lucy_live`` and
is importable there only as ``bl_ext.<repo>.lucy_live``. A new process (Blender's own
``python3.11`` from a terminal, or ``subprocess`` from inside Blender) has neither, so
``import serial`` fails there. This file, run as a script, sets both up and starts the
bridge::

    EXT=~/.config/blender/5.0/extensions/user_default/lucy_live
    "$BLENDER_PYTHON" $EXT/bridge/standalone.py run --config STUDIO.toml --emulate

and :func:`bridge_command` gives that command line for this copy (with
``sys.executable``: Blender's own Python inside Blender). Standard library only at the
top: the script runs before the package is importable.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

PACKAGE = "lucy_live"
ROOT = Path(__file__).resolve().parents[1]  # the checkout, or <extensions>/<repo>/lucy_live


def wheel_site_packages(root: Path = ROOT) -> Path:
    """Where Blender unpacks the wheels of an extension installed at ``root``:
    ``<extensions>/.local/lib/pythonX.Y/site-packages`` (it may not exist: a checkout)."""
    version = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    return root.parent.parent / ".local" / "lib" / version / "site-packages"


def bridge_command(*args: str, python: list[str] | None = None) -> list[str]:
    """The command line that runs ``lucy-bridge ARGS`` from this copy of the bridge in a
    new process of ``python`` (default: this process's interpreter; in Blender its own)."""
    return [*(python or [sys.executable]), str(Path(__file__).resolve()), *args]


def _import_package(root: Path = ROOT) -> None:
    """Make ``root`` importable as the package ``lucy_live`` with its wheels on the path
    (before the other site-packages, as Blender puts them)."""
    site = wheel_site_packages(root)
    if site.is_dir() and str(site) not in sys.path:
        sys.path.insert(1, str(site))
    if PACKAGE in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(
        PACKAGE, root / "__init__.py", submodule_search_locations=[str(root)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[PACKAGE] = module
    spec.loader.exec_module(module)  # defines register/unregister only; imports nothing


def _main(argv: list[str]) -> int:
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]
    _import_package()
    cli = importlib.import_module(f"{PACKAGE}.bridge.cli")  # importable only now
    return cli.main(argv)


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
