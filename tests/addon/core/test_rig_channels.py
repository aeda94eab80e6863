"""The rig-channel conversion: the one-frame float path equals the batch path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.character_frame import CharacterFrame
from lucy_live.addon.core.landmarks import place_landmarks
from lucy_live.addon.core.pose_space import matrices_from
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

from ...humanoids import feet_from_root, humanoid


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


def _feet_on_root():
    """(rig, character): the Unreal-named humanoid with its feet hanging from its root
    bone (an IK rig that lost its constraints), and its core character."""
    rig = feet_from_root(humanoid("unreal"))
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    placed = place_landmarks(rig.names, rig.parents, rig.heads, rig.tails, found.bones)
    bones = [
        (n, tuple(h), tuple(t), rig.names[p] if p >= 0 else None, tuple(z))
        for n, h, t, p, z in zip(
            rig.names, rig.heads, rig.tails, rig.parents, rig.z_hints, strict=True
        )
    ]
    landmarks = [(lm.name, lm.bone, lm.position) for lm in placed]
    return rig, Character.from_bones(bones, landmarks, bone_map=dict(found.bones))


def _rig_heads(plan, rotation, location) -> np.ndarray:
    """Every rig bone's head (N, B, 3) as Blender poses it from the keyed channels
    (``pose[parent] @ inverse(rest[parent]) @ rest[b] @ basis``; unkeyed bones at rest)."""
    n, count = len(rotation), len(plan.names)
    basis_q = np.broadcast_to(quat.IDENTITY, (n, count, 4)).copy()
    basis_t = np.zeros((n, count, 3))
    basis_q[:, list(plan.rotated)] = rotation
    basis_t[:, list(plan.located)] = location
    basis = matrices_from(basis_q, basis_t)
    rest = matrices_from(plan.rest_rotations, plan.rest_heads)
    posed = np.zeros((n, count, 4, 4))
    for b, parent in enumerate(plan.parents.tolist()):
        local = rest[b] if parent < 0 else np.linalg.inv(rest[parent]) @ rest[b]
        above = np.eye(4) if parent < 0 else posed[:, parent]
        posed[:, b] = above @ local @ basis[:, b]
    return posed[:, :, :3, 3]


@pytest.mark.parametrize("target", ["fk", "auto"])
def test_a_foot_hanging_from_the_root_is_placed_at_the_solved_ankle(target):
    """An IK rig whose export dropped its constraints: the feet hang from the root, not
    the shins. The character hangs them from the shins (so the solved pose's foot head is
    the ankle at the end of the solved shin), and the FK drive keys each foot's location
    in its root's space, so the rig's own hierarchy puts it there, in both paths."""
    rig, character = _feet_on_root()
    index = {n: i for i, n in enumerate(rig.names)}
    char_index = {n: i for i, n in enumerate(character.bone_names)}
    foot, shin = character.roles["foot.L"], character.roles["shin.L"]
    assert rig.parents[index["foot_l"]] == index["root"]
    assert character.parents[foot] == shin  # kinematically below the shin
    rest = np.zeros((len(rig.names), 4, 4))
    rest[:, :3, :3] = quat.to_matrix(
        character.rest_orientations[[char_index[n] for n in rig.names]]
    )
    rest[:, :3, 3] = rig.heads
    rest[:, 3, 3] = 1.0
    plan = build_channel_plan(character, rig.names, rest, rig.parents, set(rig.names), target)
    assert plan.target == "fk"
    assert {index["foot_l"], index["foot_r"]} <= set(plan.located)
    assert index["calf_l"] not in plan.located  # a bone on its rig parent needs none
    performer = open_performer("sim://walk_in_place?height=1.7&seed=3")
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = SensorSamples.coerce(performer.sample(np.arange(0, 1200, 4) / performer.rate_hz))
    pose = Retargeter(profile, character).solve(samples)
    heads = pose.bone_heads()
    ankle = heads[:, shin] + quat.rotate(
        pose.rotations[:, shin], character.rest_heads[foot] - character.rest_heads[shin]
    )
    np.testing.assert_allclose(heads[:, foot], ankle, atol=1e-12)
    rotation, location = channels(plan, pose)
    previous = None
    for i in range(len(pose)):
        one_rotation, one_location = channels_one(plan, _one(pose, i), previous)
        previous = one_rotation
        np.testing.assert_allclose(one_rotation[0], rotation[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(one_location[0], location[i], rtol=0, atol=1e-9)
    shown = _rig_heads(plan, rotation, location)
    for side in "lr":
        role = character.roles[f"foot.{side.upper()}"]
        np.testing.assert_allclose(shown[:, index[f"foot_{side}"]], heads[:, role], atol=1e-9)
    # without its location keys the root would carry the foot away from the ankle
    unplaced = location.copy()
    unplaced[:, [plan.located.index(index[f"foot_{side}"]) for side in "lr"]] = 0.0
    carried = _rig_heads(plan, rotation, unplaced)[:, index["foot_l"]]
    assert np.linalg.norm(carried - ankle, axis=-1).max() > 0.1
