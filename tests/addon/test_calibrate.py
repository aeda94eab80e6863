"""A calibration take from the emulated studio: `lucy calibrate`, and a bake of it with no
profile given by hand."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ..conftest import REPO, run_lucy

pytestmark = pytest.mark.blender

# The calibration sequence in real time: every pose held 1.5 s, the loop in 30 s. (At 2x,
# 0.75 s a pose, a loaded machine failed it: the Flock connected 0.36 s after the strain
# board, the emulated performer had already begun, and the reference pose left in the take
# was shorter than the 0.5 s hold. A performer holds a calibration pose longer than that.)
MOTION = "sim://calibration?height=1.62&arm=1.1&seed=7&mount=points"


@pytest.fixture(scope="module")
def calibration_take(tmp_path_factory):
    """The embedded emulated studio (Flock on a pty, strain ADC, FreeD camera) with its
    performer devices following the calibration sequence, recorded in real time."""
    path = tmp_path_factory.mktemp("takes") / "calibration.take"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--config",
            str(REPO / "bridge" / "studios" / "emulated.toml"),
            "--emulate",
            "--emulate-motion",
            MOTION,
            "--out",
            str(path),
            "--seconds",
            "30.3",
            "--quiet-network",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr + result.stdout
    return path


def test_calibrate_command_matches_the_performer(calibration_take, ext_module, tmp_path):
    out = tmp_path / "performer.json"
    result = run_lucy("calibrate", str(calibration_take), "--out", str(out))
    assert result.returncode == 0, result.stderr + result.stdout
    assert "calibrated 12 steps" in result.stdout
    profile_module = ext_module("addon.core.profile")
    profile = profile_module.PerformerProfile.load(out)
    truth = profile_module.PerformerProfile.from_dict(
        ext_module("bridge.performers").open_performer(MOTION).calibration()
    )
    assert profile.height == pytest.approx(truth.height, abs=0.01)
    for name, length in truth.segments.items():
        assert profile.segments[name] == pytest.approx(length, abs=0.01), name
    for name, (segment, offset) in truth.landmarks.items():
        assert profile.landmarks[name][0] == segment
        assert np.linalg.norm(profile.landmarks[name][1] - offset) < 0.02, name
    np.testing.assert_allclose(profile.strain_open, truth.strain_open, atol=0.01)


def test_calibration_take_bakes_with_no_profile_given(bpy, lucy_rig, ext_module, calibration_take):
    bake = ext_module("addon.blender.bake")
    result = bake.bake_take(
        calibration_take, lucy_rig, bpy.context.scene, bake.BakeOptions(fps=30, start_frame=1)
    )
    stored = ext_module("addon.core.profile").PerformerProfile.from_dict(
        __import__("json").loads(result.action["lucy_profile"])
    )
    assert stored.height == pytest.approx(1.62, abs=0.01)
    assert "calibration" in stored.extra


def test_calibrate_names_the_missing_step(ext_module, tmp_path):
    take = tmp_path / "clap.take"
    recorded = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--source",
            "sim://hands_on_hips?seed=1&speed=max",
            "--out",
            str(take),
            "--seconds",
            "3",
            "--quiet-network",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert recorded.returncode == 0, recorded.stderr
    commands = ext_module("addon.commands")
    with pytest.raises(ValueError, match=r"step '\w+' \(.*\) not found"):
        commands.calibrate_file(take, tmp_path / "p.json")
    assert not (tmp_path / "p.json").exists()
