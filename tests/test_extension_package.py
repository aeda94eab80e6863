"""The manifest passes Blender's own validator; the zip builds and installs into bpy."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import tomllib
import zipfile

import pytest

from .bridge_record import record_take
from .conftest import REPO
from .ports import private_emulated_studio

pytestmark = pytest.mark.blender

EXTENSION_TOOL = REPO / "tools" / "extension.py"


def _tool(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXTENSION_TOOL), *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=REPO,
    )


def test_manifest_fields(bpy):
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "lucy_live" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.4.0"
    tested = re.fullmatch(r"Tested on Blender (.+) \((\d{4}-\d\d-\d\d)\)", manifest["tags"][-1])
    assert tested, manifest["tags"]
    major, minor = bpy.app.version[:2]
    assert f"{major}.{minor}" in tested[1].replace(" LTS", "").split(", "), tested[1]
    assert (major, minor) >= tuple(int(p) for p in manifest["blender_version_min"].split(".")[:2])
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert set(manifest["permissions"]) == {"network", "files"}
    for wheel in manifest["wheels"]:
        assert (REPO / wheel).is_file(), f"{wheel} missing: run `make setup`"
    excluded = manifest["build"]["paths_exclude_pattern"]
    for path in ("/tests/", "/docs/", "/bench/", "/quality/", "/.venv/"):
        assert path in excluded


def test_blender_validator_accepts_the_manifest():
    result = _tool("validate")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Success" in result.stdout


@pytest.fixture(scope="module")
def extension_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    result = _tool("build", "--out-dir", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    (zip_path,) = out.glob("lucy_live-*.zip")
    return zip_path


def test_zip_holds_the_extension_and_not_the_project_tooling(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert "wheels/pyserial-3.5-py2.py3-none-any.whl" in names
    # The only wheel: the optional extras (NDI's runtime, OpenTimelineIO) are not bundled,
    # and the code that uses them (addon/program/ndi.py) imports them inside functions.
    assert [n for n in names if n.endswith(".whl")] == ["wheels/pyserial-3.5-py2.py3-none-any.whl"]
    assert "addon/program/ndi.py" in names
    assert not any("NDIlib" in n or "libndi" in n for n in names)
    assert "rigs/build_lucy.py" in names and "addon/registration.py" in names
    for prefix in ("tests/", "docs/", "bench/", "quality/", ".venv", ".git/", "tools/"):
        assert not any(n.startswith(prefix) for n in names), prefix
    assert not any(n.endswith("metrics.py") for n in names)  # the tests' and benches' only
    assert not any("__pycache__" in n or n.endswith(".blend") for n in names)


def test_zip_installs_into_bpy_and_works(extension_zip, tmp_path):
    script = textwrap.dedent(
        f"""
        import sys
        import bpy
        result = bpy.ops.extensions.package_install_files(
            filepath={str(extension_zip)!r}, repo="user_default", enable_on_install=True)
        assert result == {{"FINISHED"}}, result
        assert "bl_ext.user_default.lucy_live" in bpy.context.preferences.addons
        bpy.ops.wm.read_homefile(use_empty=True)
        assert bpy.ops.lucy.build_rig() == {{"FINISHED"}}
        assert len(bpy.data.objects["Lucy"].data.bones) == 62
        print("INSTALLED-OK")
        """
    )
    user = tmp_path / "user"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        timeout=300,
    )
    assert "INSTALLED-OK" in result.stdout, result.stdout[-2000:] + result.stderr[-3000:]
    # Blender unpacked the bundled pyserial wheel for the extension's own use
    site = (
        user
        / "extensions"
        / ".local"
        / "lib"
        / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    )
    assert (site / "site-packages" / "serial" / "__init__.py").is_file()


def test_zip_installs_bakes_disables_and_uninstalls_on_this_blender(extension_zip, tmp_path):
    """The extension's whole life on the Blender of this venv (each of ``make test``'s
    Blenders runs it): installed from the zip, it builds Lucy, bakes a real take and saves
    the file; disabled, its operators are gone; uninstalled, its files are gone."""
    take = record_take(
        "sim://calisthenics?height=1.70&seed=2&speed=max", tmp_path / "calisthenics.take", 2
    )
    baked = tmp_path / "baked.blend"
    script = textwrap.dedent(
        f"""
        import os, sys
        import bpy
        print("BLENDER", bpy.app.version_string)
        result = bpy.ops.extensions.package_install_files(
            filepath={str(extension_zip)!r}, repo="user_default", enable_on_install=True)
        assert result == {{"FINISHED"}}, result
        module = "bl_ext.user_default.lucy_live"
        assert module in bpy.context.preferences.addons
        bpy.ops.wm.read_homefile(use_empty=True)
        assert bpy.ops.lucy.build_rig() == {{"FINISHED"}}
        rig = bpy.data.objects["Lucy"]
        assert len(rig.data.bones) == 62
        bpy.context.view_layer.objects.active = rig
        result = bpy.ops.lucy.bake_take(
            filepath={str(take)!r}, target="fk", fps=30, at_timecode=False, start_frame=1)
        assert result == {{"FINISHED"}}, result
        action = rig.animation_data.action
        print("BAKED", action.name, len(action.slots), tuple(action.frame_range))
        bpy.ops.wm.save_as_mainfile(filepath={str(baked)!r})
        result = bpy.ops.preferences.addon_disable(module=module)
        assert result == {{"FINISHED"}}, result
        assert module not in bpy.context.preferences.addons
        assert not hasattr(bpy.types, "LUCY_OT_build_rig")
        repos = bpy.context.preferences.extensions.repos
        index = next(i for i, r in enumerate(repos) if r.module == "user_default")
        directory = os.path.join(repos[index].directory, "lucy_live")
        assert os.path.isdir(directory), directory
        result = bpy.ops.extensions.package_uninstall(repo_index=index, pkg_id="lucy_live")
        assert result == {{"FINISHED"}}, result
        assert not os.path.exists(directory), os.listdir(directory)
        print("LIFE-OK")
        """
    )
    user = tmp_path / "user"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        timeout=300,
    )
    assert "LIFE-OK" in result.stdout, result.stdout[-3000:] + result.stderr[-3000:]
    assert "BAKED calisthenics 1 (1.0, 61.0)" in result.stdout, result.stdout[-2000:]
    assert baked.stat().st_size > 100_000


# Blender's own Python has no pyserial: hide the one in this virtual environment, so that
# only the wheel Blender unpacks for the extension can be found (PathFinder over sys.path
# without this environment's site-packages; everything else imports as usual).
HIDE_VENV_SERIAL = """
import importlib.abc, importlib.machinery, os, sys, sysconfig
VENV_SITE = os.path.realpath(sysconfig.get_paths()["purelib"])
class BlendersOwnPython(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "serial":
            return None
        search = [p for p in sys.path if os.path.realpath(p) != VENV_SITE]
        spec = importlib.machinery.PathFinder.find_spec(name, search)
        if spec is None:
            raise ModuleNotFoundError("No module named 'serial'", name=name)
        return spec
sys.meta_path.insert(0, BlendersOwnPython())
"""


def test_installed_bridge_finds_the_bundled_pyserial_in_blender_and_in_a_new_process(
    extension_zip, tmp_path
):
    """Installed from the zip: inside Blender the bridge's serial modules import with the
    wheel Blender unpacked; and ``bridge/standalone.py`` runs the emulated studio (Flock
    of Birds on a pty, through pyserial) in a new process of a Python that has numpy but
    no pyserial, as Blender's own has."""
    numpy_only = tmp_path / "blender-python"
    numpy_only.mkdir()
    import numpy

    for name in ("numpy", "numpy.libs"):
        source = os.path.join(os.path.dirname(os.path.dirname(numpy.__file__)), name)
        if os.path.exists(source):
            (numpy_only / name).symlink_to(source)
    studio_config = private_emulated_studio(tmp_path)
    script = HIDE_VENV_SERIAL + textwrap.dedent(
        f"""
        import importlib, subprocess
        import bpy
        try:
            import serial
            raise SystemExit("pyserial found before the extension was installed")
        except ModuleNotFoundError:
            pass
        result = bpy.ops.extensions.package_install_files(
            filepath={str(extension_zip)!r}, repo="user_default", enable_on_install=True)
        assert result == {{"FINISHED"}}, result
        ext = "bl_ext.user_default.lucy_live"
        for name in ("bridge.transports.serial_port", "bridge.runtime", "bridge.cli"):
            importlib.import_module(f"{{ext}}.{{name}}")
        import serial
        print("SERIAL", serial.__file__)
        standalone = importlib.import_module(f"{{ext}}.bridge.standalone")
        command = standalone.bridge_command(
            "record", "--config", {str(studio_config)!r}, "--emulate",
            "--seconds", "1", "--out", {str(tmp_path / "studio.take")!r}, "--quiet-network",
            python=[sys.executable, "-S"])
        print("COMMAND", command[2])
        child = subprocess.run(command, capture_output=True, text=True, timeout=60,
                               env=dict(os.environ, PYTHONPATH={str(numpy_only)!r}))
        print(child.stdout, child.stderr)
        print("RC", child.returncode)
        """
    )
    user = tmp_path / "user"
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env=dict(os.environ, BLENDER_USER_RESOURCES=str(user)),
        check=False,
        timeout=300,
    )
    out = result.stdout
    assert "RC 0" in out, out[-3000:] + result.stderr[-3000:]
    local = user / "extensions" / ".local"
    assert f"SERIAL {local}" in out  # the wheel Blender unpacked, not this venv's
    extension = user / "extensions" / "user_default" / "lucy_live"
    assert f"COMMAND {extension / 'bridge' / 'standalone.py'}" in out
    flock = re.search(r"flock: (\d+) records, (\d+) errors", out)
    assert flock and int(flock[1]) > 100 and flock[2] == "0", out[-2000:]
    assert (tmp_path / "studio.take").stat().st_size > 1000


def test_standalone_bridge_without_the_wheel_says_serial_is_missing(tmp_path):
    """The same Python with no wheel beside the copy: the failure the issue reported, so
    the test above can fail."""
    numpy_only = tmp_path / "blender-python"
    numpy_only.mkdir()
    import numpy

    (numpy_only / "numpy").symlink_to(os.path.dirname(numpy.__file__))
    command = [sys.executable, "-S", str(REPO / "bridge" / "standalone.py"), "--help"]
    child = subprocess.run(
        command,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(numpy_only)),
        timeout=60,
        check=False,
    )
    assert child.returncode != 0 and "No module named 'serial'" in child.stderr
