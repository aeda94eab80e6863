"""The manifest passes Blender's own validator; the zip builds and installs into bpy."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import tomllib
import zipfile

import pytest

from .conftest import REPO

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


def test_manifest_fields():
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "lucy_live" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.4.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert set(manifest["permissions"]) == {"network", "files"}
    for wheel in manifest["wheels"]:
        assert (REPO / wheel).is_file(), f"{wheel} missing: run `make setup`"
    excluded = manifest["build"]["paths_exclude_pattern"]
    for path in ("/tests/", "/docs/", "/bench/", "/.venv/"):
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
    assert "rigs/build_lucy.py" in names and "addon/registration.py" in names
    for prefix in ("tests/", "docs/", "bench/", ".venv", ".git/", "tools/"):
        assert not any(n.startswith(prefix) for n in names), prefix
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
