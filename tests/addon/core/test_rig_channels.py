"""The rig-channel conversion: the one-frame float path equals the batch path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.character_frame import CharacterFrame
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.addon.core.rig_channels import (
    ChannelPlanError,
    build_channel_plan,
    channels,
    channels_one,
)
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body import SensorSamples
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def _rest_matrices(c: Character) -> np.ndarray:
    rest = np.zeros((len(c.bone_names), 4, 4))
    rest[:, :3, :3] = quat.to_matrix(c.rest_orientations)
    rest[:, :3, 3] = c.rest_heads
    rest[:, 3, 3] = 1.0
    return rest


def _one(pose, i):
    """Frame ``i`` of a pose, as a pose of one frame."""
    one = type(pose)(
        pose.character,
        pose.rotations[i : i + 1],
        pose.hips_position[i : i + 1],
        pose.ik_targets[i : i + 1],
        pose.ik_poles[i : i + 1],
        pose.planted[i : i + 1],
    )
    return one


def _in_another_frame(c: Character) -> Character:
    """Lucy as an FBX-like armature would give her: turned, scaled, offset."""
    frame = CharacterFrame(quat.from_axis_angle(np.array([1.0, 0, 0]), np.pi / 2), 0.01)
    return dataclasses.replace(c, frame=frame.standing_on_floor(0.3))


@pytest.mark.parametrize("variant", ["lucy", "frame-and-turns"])
@pytest.mark.parametrize("target", ["ik", "fk"])
@pytest.mark.parametrize("method", [Retargeter, NaiveRetargeter], ids=["tables", "naive"])
def test_one_frame_channels_equal_the_batch(lucy, target, method, variant):
    performer = open_performer("sim://calisthenics?height=1.7&seed=1")
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = SensorSamples.coerce(performer.sample(np.arange(240) / performer.rate_hz))
    pose = method(profile, lucy).solve(samples)
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    character, turns = lucy, None
    if variant != "lucy":
        character = _in_another_frame(lucy)
        rng = np.random.default_rng(5)
        turns = quat.normalise(np.array([1.0, 0, 0, 0]) + 0.2 * rng.normal(size=(62, 4)))
        pose = type(pose)(
            character,
            pose.rotations,
            pose.hips_position,
            pose.ik_targets,
            pose.ik_poles,
            pose.planted,
        )
    plan = build_channel_plan(
        character, lucy.bone_names, _rest_matrices(lucy), lucy.parents, deform, target, turns
    )
    rotation, location = channels(plan, pose)
    assert rotation.shape == (240, len(plan.rotated), 4)
    assert location.shape == (240, len(plan.located), 3)
    previous = None
    for i in range(len(pose)):
        one_rotation, one_location = channels_one(plan, _one(pose, i), previous)
        previous = one_rotation
        np.testing.assert_allclose(one_rotation[0], rotation[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(one_location[0], location[i], rtol=0, atol=1e-9)
    assert np.abs(location).max() > 0.05  # the controls and root really move


def test_a_rig_without_ik_controls_is_refused_for_the_ik_target(lucy):
    keep = [i for i, n in enumerate(lucy.bone_names) if "_ik" not in n]
    names = [lucy.bone_names[i] for i in keep]
    with pytest.raises(ChannelPlanError, match=r"no hand_ik\.L, hand_ik\.R.*bake with target 'fk'"):
        build_channel_plan(lucy, names, _rest_matrices(lucy)[keep], [-1] * len(keep), set(), "ik")
