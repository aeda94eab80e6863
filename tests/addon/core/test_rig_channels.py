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
    armature_space_pose,
    build_channel_plan,
    channels,
    channels_one,
)
from lucy_live.addon.core.rig_controls import RIGIFY, ControlSet, Follower, Switch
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


def _own_controls_set():
    """Lucy's bones driven as a rig's own controls would be: followers with rest offsets
    (the IK controls stand for the hands and feet, ``torso`` for the hips, the upper arms
    for themselves), poles, a still control."""
    return ControlSet(
        kind=RIGIFY,
        ik=(
            Follower("torso", "hips", located=True),
            Follower("hand_ik.L", "forearm.L", located=True),
            Follower("hand_ik.R", "hand.R", located=True),
            Follower("foot_ik.L", "foot.L", located=True),
            Follower("foot_ik.R", "shin.R", located=True),
            Follower("upper_arm.L", "upper_arm.L"),
            Follower("head", "head"),
        ),
        fk=(Follower("torso", "hips", located=True), Follower("thigh.L", "thigh.L")),
        poles=((0, "elbow_pole.L"), (1, "elbow_pole.R"), (2, "knee_pole.L"), (3, "knee_pole.R")),
        still_ik=("spine",),
        switches=(Switch("hand_ik.L", prop="ik_fk"),),
        keys_deform=False,
    )


@pytest.mark.parametrize("target", ["auto", "fk"])
def test_own_controls_one_frame_equals_the_batch(lucy, target):
    performer = open_performer("sim://calisthenics?height=1.7&seed=2")
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = SensorSamples.coerce(performer.sample(np.arange(120) / performer.rate_hz))
    pose = Retargeter(profile, lucy).solve(samples)
    controls = _own_controls_set()
    args = (lucy, lucy.bone_names, _rest_matrices(lucy), lucy.parents, set(), target)
    first = build_channel_plan(*args, controls=controls)
    assert first.target == ("ik" if target == "auto" else "fk")
    assert first.controls_kind == "rigify"
    index = {n: i for i, n in enumerate(lucy.bone_names)}
    # the controls' rig parents (chest, neck, shoulder.L ...) are not known: to be measured
    assert first.unresolved and index["root"] not in first.unresolved
    follow = {p: index["torso"] for p in first.unresolved}
    plan = build_channel_plan(*args, controls=controls, parent_follow=follow)
    assert plan.unresolved == ()
    rotation, location = channels(plan, pose)
    previous = None
    for i in range(len(pose)):
        one_rotation, one_location = channels_one(plan, _one(pose, i), previous)
        previous = one_rotation
        np.testing.assert_allclose(one_rotation[0], rotation[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(one_location[0], location[i], rtol=0, atol=1e-9)
    if plan.still:
        np.testing.assert_array_equal(rotation[:, plan.still[0]], [[1, 0, 0, 0]] * len(pose))
    # a follower moves rigidly with its bone: its head keeps the rest offset
    deltas, heads = armature_space_pose(plan, pose)
    bone_heads = pose.bone_heads()
    control, bone = (
        index["hand_ik.L" if plan.target == "ik" else "thigh.L"],
        index["forearm.L" if plan.target == "ik" else "thigh.L"],
    )
    offset = plan.rest_heads[control] - plan.rest_heads[bone]
    np.testing.assert_allclose(deltas[:, control], pose.rotations[:, bone], atol=1e-12)
    np.testing.assert_allclose(
        heads[:, control], bone_heads[:, bone] + quat.rotate(pose.rotations[:, bone], offset)
    )
    assert np.abs(rotation).max() > 0 and (plan.target == "fk" or np.abs(location).max() > 0.05)


def test_auto_resolves_to_ik_where_the_rig_has_the_controls_else_fk(lucy):
    rest = _rest_matrices(lucy)
    plan = build_channel_plan(lucy, lucy.bone_names, rest, lucy.parents, set(), "auto")
    assert plan.target == "ik" and plan.controls_kind == "lucy"
    keep = [i for i, n in enumerate(lucy.bone_names) if "_ik" not in n]
    names = [lucy.bone_names[i] for i in keep]
    plan = build_channel_plan(lucy, names, rest[keep], [-1] * len(keep), set(), "auto")
    assert plan.target == "fk" and plan.controls_kind == "deform bones"
