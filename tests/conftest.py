"""Shared test set-up.

Blender-side tests run in the real bpy module with a private, temporary Blender user
directory (set before bpy is first imported), and load this checkout as an extension
exactly as Blender does (see ``addon/blender/extension_loader.py``). Mark a whole file
``pytestmark = pytest.mark.blender``: ``make test`` also runs those on Blender 4.5 LTS.

The two sides run in separate processes (``pytest -m "not blender"``, ``pytest -m
blender``; a bare ``pytest`` runs the pure side unless every path it is given is a Blender
file). The pure side imports the project as ``lucy_live``; the Blender side reaches it only
through the extension Blender loaded (``ext_module``), so that every module has one name
in a process. Each run ends by checking that (:mod:`tests.import_names`).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

from .blender_deprecations import Collected, judge
from .import_names import modules_loaded_twice

# Fuzzing explores new random examples on every developer run; CI (CI=true) replays a
# fixed, derandomised set so that a submission's result does not depend on the draw.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="lucy-test-blender-"))

REPO = Path(__file__).resolve().parents[1]
BLENDER_FILE_MARK = "pytestmark = pytest.mark.blender"


def _is_blender_file(path: Path) -> bool:
    return path.suffix == ".py" and BLENDER_FILE_MARK in path.read_text(encoding="utf-8")


def _blender_side(config) -> bool:
    """Whether this process runs the Blender-side test files (else the pure ones)."""
    expression = (config.option.markexpr or "").strip()
    if expression:
        return expression == "blender"
    files = [Path(arg.split("::")[0]) for arg in config.args]
    files = [f for f in files if f.is_file()]
    return bool(files) and all(_is_blender_file(f) for f in files)


def pytest_ignore_collect(collection_path: Path, config):
    """Collect only this side's files: importing the other side's would load the project
    under its other name (a Blender file is never imported by the pure side, and back)."""
    side = _blender_side(config)
    if collection_path.is_dir():
        # A folder with none of this side's files is skipped whole, so that its
        # conftest.py (which may import the project under the other side's name) never runs.
        tests = list(collection_path.rglob("test_*.py"))
        if tests and not any(_is_blender_file(f) == side for f in tests):
            return True
        return None
    is_test_file = collection_path.name.startswith("test_") and collection_path.suffix == ".py"
    if is_test_file and _is_blender_file(collection_path) != side:
        return True
    return None


_DEPRECATIONS = Collected()


def pytest_warning_recorded(warning_message, when, nodeid, location):
    """Every deprecation warning of the run, with where it came from (blender_deprecations)."""
    del when, location
    _DEPRECATIONS.warning(
        warning_message.category.__name__,
        str(warning_message.message),
        nodeid,
        f"{warning_message.filename}:{warning_message.lineno}",
    )


def pytest_runtest_logreport(report):
    """Deprecation lines Blender printed during a test (pytest captured them)."""
    for name, text in report.sections:
        if name.startswith("Captured "):
            _DEPRECATIONS.printed(text, report.nodeid, name.removeprefix("Captured "))


def pytest_sessionfinish(session, exitstatus):
    """Fail the run if any project file was loaded under two module names, or (a run that
    imported ``bpy``) if Blender warned of a deprecation not on its version's known list."""
    twice = modules_loaded_twice(sys.modules)
    if twice:
        lines = "\n".join(f"  {path}: {', '.join(names)}" for path, names in twice.items())
        sys.stderr.write(f"\nproject modules loaded under two names:\n{lines}\n")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    if "bpy" in sys.modules:
        app = sys.modules["bpy"].app
        failed, lines = judge(_DEPRECATIONS, tuple(app.version), app.version_string)
        sys.stderr.write("\n" + "\n".join(lines) + "\n")
        if failed:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED
    _EXIT_STATUS[0] = int(session.exitstatus)


_EXIT_STATUS = [0]


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """After a run that imported ``bpy``: leave the process at once with pytest's status.
    Blender 4.5's own exit (its C atexit handlers, after Python's finalisation) once hung
    on CI with every thread in a futex wait, after every test had passed and the summary
    was printed; nothing is left to do by then but free memory."""
    del config
    if "bpy" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[0])


SHARED_DATA = REPO.parent / "shared" / "data"
MOCAP = SHARED_DATA / "mocap"


def mocap_clip_or_skip(relative: str) -> Path:
    """A CMU clip under ``../shared/data/mocap``, or skip the test saying what is missing."""
    path = MOCAP / relative
    if not path.exists():
        pytest.skip(f"shared mocap clip {relative} not found under {MOCAP} (needs ../shared)")
    return path


@pytest.fixture(scope="session")
def bpy():
    import bpy as bpy_module

    return bpy_module


@pytest.fixture(scope="session")
def lucy_ext(bpy):
    """The add-on as Blender loaded it: the package ``bl_ext.<repo>.lucy_live``."""
    from lucy_live.addon.blender.extension_loader import load_checkout_as_extension

    return load_checkout_as_extension(REPO)


@pytest.fixture(scope="session")
def ext_module(lucy_ext):
    """Import a submodule of the loaded extension: ``ext_module("rigs.build_lucy")``
    (session scope, so module-scoped fixtures that build a rig once can use it)."""

    def load(relative: str):
        return importlib.import_module(f"{lucy_ext.__name__}.{relative}")

    return load


@pytest.fixture
def empty_scene(bpy, lucy_ext):
    """A new empty file (File > New, empty), the extension still enabled."""
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene


@pytest.fixture
def lucy_rig(empty_scene, ext_module):
    """Lucy built into a new empty file by the extension's own builder."""
    return ext_module("rigs.build_lucy").build_lucy_rig(empty_scene)


def run_lucy(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run the real ``lucy`` command (this interpreter's), capturing its output."""
    return subprocess.run(
        [sys.executable, "-m", "lucy_live.addon.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@pytest.fixture(scope="session")
def built_rig_file(tmp_path_factory) -> Path:
    """A Lucy .blend made once per session by ``lucy build-rig``."""
    out = tmp_path_factory.mktemp("rig") / "lucy.blend"
    result = run_lucy("build-rig", "--out", str(out))
    assert result.returncode == 0, result.stderr + result.stdout
    return out
