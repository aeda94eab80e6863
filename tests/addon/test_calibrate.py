"""A calibration take from the emulated studio: `lucy calibrate`, and a bake of it with no
profile given by hand."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ..cast_takes import Performance, cast_entry, write_cast_take
from ..conftest import run_lucy
from ..ports import private_emulated_studio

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
    folder = tmp_path_factory.mktemp("takes")
    path = folder / "calibration.take"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--config",
            str(private_emulated_studio(folder)),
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


# -- calibration per performer: two performers' calibration sequences in one take --------

DUET = {
    0: ("anna", "sim://calibration?height=1.62&arm=1.1&seed=7&mount=points"),
    1: ("ben", "sim://calibration?height=1.86&leg=0.95&seed=11&mount=points"),
}


@pytest.fixture(scope="module")
def duet_calibration(ext_module, tmp_path_factory):
    """Two performers doing the calibration sequence side by side on one stream (a frame
    each per cycle at 60 Hz, 30.5 s), on real devices: the cast carries no profiles."""
    performers = ext_module("bridge.performers")
    times = np.arange(int(30.5 * 60)) / 60.0
    played = {i: performers.open_performer(url) for i, (_, url) in DUET.items()}
    path = tmp_path_factory.mktemp("takes") / "duet-calibration.take"
    header = {
        "cast": [cast_entry(i, name, [f"flock-{name}"], None) for i, (name, _) in DUET.items()],
        "performers": {f"flock-{name}": None for name, _ in DUET.values()},
    }
    write_cast_take(
        path,
        ext_module("common.take"),
        ext_module("common.wire"),
        [Performance.of(i, p.sample(times)) for i, p in played.items()],
        header,
        stray={100: 3},  # one frame of a performer the cast lacks
    )
    truths = {i: p.calibration() for i, p in played.items()}
    return path, truths


def test_calibrate_one_performer_of_a_take_of_two(duet_calibration, ext_module, tmp_path):
    take, truths = duet_calibration
    profile_module = ext_module("addon.core.profile")
    out = tmp_path / "ben.json"
    result = run_lucy("calibrate", str(take), "--performer", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr + result.stdout
    assert "1 frames of unknown performer ids {3} skipped" in result.stdout
    commands = ext_module("addon.commands")
    anna = commands.calibrate_file(take, tmp_path / "anna.json")  # performer 0 by default
    ben = profile_module.PerformerProfile.load(out)
    for performer, profile in ((0, anna), (1, ben)):
        truth = profile_module.PerformerProfile.from_dict(truths[performer])
        assert profile.name == DUET[performer][0]  # the cast's name for the id
        assert profile.height == pytest.approx(truth.height, abs=0.01), performer
        for name, length in truth.segments.items():
            assert profile.segments[name] == pytest.approx(length, abs=0.01), (performer, name)
    assert abs(anna.height - ben.height) > 0.2
    with pytest.raises(ValueError, match=r"performer 4 is not .* 0 \('anna'\), 1 \('ben'\)"):
        commands.calibrate_file(take, tmp_path / "nobody.json", performer=4)
    assert not (tmp_path / "nobody.json").exists()


def test_a_bake_calibrates_the_performer_it_bakes(bpy, lucy_rig, ext_module, duet_calibration):
    """No profile in the cast: the bake of performer 1 calibrates performer 1's frames."""
    take, truths = duet_calibration
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(fps=30, start_frame=1, performer=1)
    result = bake.bake_take(take, lucy_rig, bpy.context.scene, options, report=lambda *_: None)
    stored = json.loads(result.action["lucy_profile"])
    assert stored["name"] == "ben"
    assert stored["height"] == pytest.approx(truths[1]["height"], abs=0.01)
    assert result.action.name == "duet-calibration ben"
