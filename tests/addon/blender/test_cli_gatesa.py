"""``lucy bake`` of takes and profiles that only look right (issue 21, add-on-side
gates): each ends in one line naming what is wrong and a non-zero exit, never a
traceback, and a crafted take's absurd frames never reach the keys."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ...conftest import run_lucy

pytestmark = pytest.mark.blender


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 2 s take of a virtual performer (its profile in the header's cast), recorded by
    the bridge's own command."""
    out = tmp_path_factory.mktemp("gatesa") / "clap.take"
    argv = [sys.executable, "-m", "lucy_live.bridge", "record", "--source"]
    argv += ["sim://clap?seed=5&speed=max", "--seconds", "2", "--quiet-network"]
    result = subprocess.run(
        [*argv, "--out", str(out)], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr + result.stdout
    return out


def _rewritten(ext_module, source, out, header_change=None, frame_change=None):
    """``source`` written again as ``out`` by the project's own take writer: its header
    changed by ``header_change(header)``, each frame by ``frame_change(k, frame)``."""
    take, wire = ext_module("common.take"), ext_module("common.wire")
    loaded = take.load(source)
    header = {k: v for k, v in loaded.header.items() if k not in ("format", "version")}
    if header_change is not None:
        header_change(header)
    with take.TakeWriter(out, header) as writer:
        for k, frame in enumerate(loaded.frames):
            if frame_change is not None:
                frame_change(k, frame)
            writer.append_frame(wire.encode(frame))
    return out


def _one_error_line(result, *needles):
    assert result.returncode != 0, result.stdout + result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, result.stderr
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


def test_bake_of_a_header_whose_performers_is_a_list_names_the_field(
    recorded, ext_module, tmp_path
):
    def odd(header):
        header["performers"] = [1, 2, 3]

    path = _rewritten(ext_module, recorded, tmp_path / "odd.take", header_change=odd)
    result = run_lucy("bake", str(path), "--out", str(tmp_path / "o.blend"))
    _one_error_line(result, "header 'performers' is [1, 2, 3]", '"performers": an object')
    assert not (tmp_path / "o.blend").exists()


def test_bake_profile_of_a_500_m_performer_is_refused(recorded, ext_module, tmp_path):
    profile = ext_module("common.take").load(recorded).header["cast"][0]["profile"]
    giant = tmp_path / "giant.json"
    giant.write_text(json.dumps({**profile, "height": 500.0}), encoding="utf-8")
    result = run_lucy(
        "bake", str(recorded), "--out", str(tmp_path / "o.blend"), "--profile", str(giant)
    )
    _one_error_line(result, str(giant), "profile.height", "500")
    assert not (tmp_path / "o.blend").exists()


def test_bake_of_a_take_whose_cast_profile_is_a_500_m_performer_is_refused(
    recorded, ext_module, tmp_path
):
    def giant(header):
        header["cast"][0]["profile"]["height"] = 500.0

    path = _rewritten(ext_module, recorded, tmp_path / "giant.take", header_change=giant)
    result = run_lucy("bake", str(path), "--out", str(tmp_path / "o.blend"))
    _one_error_line(result, "profile.height", "500")


def test_bake_of_a_crafted_take_keys_no_absurd_value(recorded, ext_module, tmp_path, bpy):
    """Before the gate a 1e30 m position reached the keys (4.4e28) and the bake said 0."""

    def absurd(k, frame):
        if k % 10 == 5:
            frame.positions[:] = 1e30

    path = _rewritten(ext_module, recorded, tmp_path / "crafted.take", frame_change=absurd)
    out = tmp_path / "crafted.blend"
    result = run_lucy("bake", str(path), "--out", str(out))
    assert result.returncode == 0, result.stderr + result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    writer = ext_module("addon.blender.action_writer")
    values = [
        point.co[1]
        for arm in bpy.data.objects
        if arm.type == "ARMATURE"
        for curve in writer.channelbag_for(arm).fcurves
        for point in curve.keyframe_points
    ]
    assert values and max(abs(v) for v in values) < 1e3
