"""A live stream solved one frame at a time gives the same pose as the whole take at once.

Live driving calls ``solve`` with N = 1 frame per call; a bake calls it once with the whole
take. Both keep filter, hold and planting state between calls, so the two must agree on
every output of :class:`CharacterPose` (rotations, hips position, IK targets and poles,
planted flags and the forward-kinematics bone heads). Small-N fast paths (Python floats
instead of numpy for a live frame) are covered by this test: they only differ from the
vectorised path by floating-point rounding, far below the 1e-9 tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter, RetargetOptions
from lucy_live.bridge.performers import open_performer
from lucy_live.common.body import SensorSamples
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from .test_limb_bends import lucy_wrong_rest

# Walking plants and releases feet; dropouts exercise the hold of the last valid reading;
# clapping and hands on knees exercise the contact refinement; the turn the twist filter.
TAKES = (
    "sim://walk_in_place?height=1.8&seed=3",
    "sim://clap?height=1.55&arm=1.08&leg=0.95&shoulders=0.95&seed=7&dropout=0.1",
    "sim://hands_on_knees?height=1.9&arm=0.93&leg=1.05&shoulders=1.05&seed=2",
    "sim://turn?height=1.7&seed=5&neck_noise_deg=2",
    "sim://calisthenics?height=1.7&seed=1",
)
FRAMES = 300


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def _frame(frames: SensorSamples, i: int) -> SensorSamples:
    return SensorSamples(
        frames.times_s[i : i + 1],
        frames.positions[i : i + 1],
        frames.orientations[i : i + 1],
        frames.valid[i : i + 1],
        frames.strain[i : i + 1],
    )


OUTPUTS = ("rotations", "hips_position", "ik_targets", "ik_poles", "planted")


@pytest.mark.parametrize("method", [Retargeter, NaiveRetargeter], ids=["tables", "naive"])
@pytest.mark.parametrize("url", TAKES)
def test_frame_by_frame_equals_the_whole_take(url, method, lucy):
    performer = open_performer(url)
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(FRAMES) / performer.rate_hz
    frames = SensorSamples.coerce(performer.sample(times))
    whole = method(profile, lucy).solve(frames)
    live_solver = method(profile, lucy)
    live = [live_solver.solve(_frame(frames, i)) for i in range(FRAMES)]
    for name in OUTPUTS:
        stacked = np.concatenate([getattr(pose, name) for pose in live])
        expected = getattr(whole, name)
        assert stacked.shape == expected.shape, name
        if name == "planted":
            np.testing.assert_array_equal(stacked, expected, err_msg=name)
        else:
            np.testing.assert_allclose(stacked, expected, rtol=0, atol=1e-9, err_msg=name)
    heads = np.concatenate([pose.bone_heads() for pose in live])
    np.testing.assert_allclose(heads, whole.bone_heads(), rtol=0, atol=1e-9, err_msg="heads")
    assert np.isfinite(whole.rotations).all()


def test_a_stream_may_mix_single_frames_and_batches(lucy):
    """The live path (N = 1) and the vectorised one share the solver's state."""
    performer = open_performer(TAKES[0])
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(FRAMES) / performer.rate_hz
    frames = SensorSamples.coerce(performer.sample(times))
    whole = Retargeter(profile, lucy).solve(frames)
    solver = Retargeter(profile, lucy)

    def batch(a, b):
        return SensorSamples(
            frames.times_s[a:b],
            frames.positions[a:b],
            frames.orientations[a:b],
            frames.valid[a:b],
            frames.strain[a:b],
        )

    poses = [solver.solve(batch(0, 100))]
    poses += [solver.solve(_frame(frames, i)) for i in range(100, 200)]
    poses.append(solver.solve(batch(200, FRAMES)))
    for name in ("rotations", "hips_position", "ik_targets", "ik_poles"):
        stacked = np.concatenate([getattr(pose, name) for pose in poses])
        np.testing.assert_allclose(stacked, getattr(whole, name), rtol=0, atol=1e-9, err_msg=name)


@pytest.mark.parametrize(
    "options",
    [
        RetargetOptions(position_filter=None, twist_filter=None),
        RetargetOptions(refine_contacts=False, plant_feet=False, softness=0.0),
    ],
    ids=["unfiltered", "no-refinement-no-planting"],
)
def test_options_are_honoured_frame_by_frame(options, lucy):
    performer = open_performer(TAKES[1])
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(120) / performer.rate_hz
    frames = SensorSamples.coerce(performer.sample(times))
    for method in (Retargeter, NaiveRetargeter):
        whole = method(profile, lucy, options=options).solve(frames)
        solver = method(profile, lucy, options=options)
        live = [solver.solve(_frame(frames, i)) for i in range(len(times))]
        for name in ("rotations", "hips_position", "ik_targets", "ik_poles"):
            stacked = np.concatenate([getattr(pose, name) for pose in live])
            np.testing.assert_allclose(stacked, getattr(whole, name), atol=1e-9, err_msg=name)


@pytest.mark.parametrize("method", [Retargeter, NaiveRetargeter], ids=["tables", "naive"])
def test_the_batch_path_at_one_frame_equals_the_live_path(method, lucy):
    """The reference (vectorised) path is exercised at N = 1 too: forced with path="batch",
    frame by frame, it gives what the live path gives frame by frame."""
    performer = open_performer(TAKES[1])
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(150) / performer.rate_hz
    frames = SensorSamples.coerce(performer.sample(times))
    batch_solver, live_solver = method(profile, lucy), method(profile, lucy)
    for i in range(len(times)):
        one = _frame(frames, i)
        by_batch = batch_solver.solve(one, path="batch")
        by_live = live_solver.solve(one, path="live")
        for name in OUTPUTS:
            np.testing.assert_allclose(
                getattr(by_live, name), getattr(by_batch, name), rtol=0, atol=1e-9, err_msg=name
            )


def test_the_live_path_refuses_more_than_one_frame(lucy):
    performer = open_performer(TAKES[0])
    profile = PerformerProfile.from_dict(performer.calibration())
    frames = SensorSamples.coerce(performer.sample(np.arange(3) / performer.rate_hz))
    with pytest.raises(ValueError, match="one frame at a time, got 3"):
        Retargeter(profile, lucy).solve(frames, path="live")


@pytest.mark.parametrize("method", [Retargeter, NaiveRetargeter], ids=["tables", "naive"])
def test_the_anatomical_bend_rule_is_the_same_frame_by_frame(method):
    """A character whose rest knees bend backwards and elbows forwards (replaced by the
    anatomical bend planes, :mod:`lucy_live.addon.core.solver.bends`): both paths give the
    same pose, and its limbs are not Lucy's."""
    wrong = lucy_wrong_rest()
    performer = open_performer(TAKES[2])
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(120) / performer.rate_hz
    frames = SensorSamples.coerce(performer.sample(times))
    whole = method(profile, wrong).solve(frames)
    solver = method(profile, wrong)
    live = [solver.solve(_frame(frames, i)) for i in range(len(times))]
    for name in OUTPUTS:
        stacked = np.concatenate([getattr(pose, name) for pose in live])
        np.testing.assert_allclose(stacked, getattr(whole, name), rtol=0, atol=1e-9, err_msg=name)
    normals = solver.plan.rest_limbs.leg.normal
    assert (normals[:, 0] > 0.99).all()  # knees forward: cross(forward, down) is +X
