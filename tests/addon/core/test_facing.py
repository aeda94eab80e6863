"""Which way a rig faces from its anatomy, and sides checked against it: a VRM 0.x after
Blender's glTF import faces +Y with an identity object rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core import facing as fc

from ...humanoids import humanoid


def _turned(rig, yaw):
    return fc.turn(rig.world(rig.heads), yaw), fc.turn(rig.world(rig.tails), yaw)


@pytest.mark.parametrize("kind", ["mixamo", "unreal", "vrm", "unnamed"])
@pytest.mark.parametrize("pose", ["T", "A"])
@pytest.mark.parametrize("degrees", [0, 180, 90, -90, 30])
def test_a_rig_facing_any_way_is_detected_and_turned_to_face_minus_y(kind, pose, degrees):
    rig = humanoid(kind, pose, fbx=kind == "mixamo")
    heads, tails = _turned(rig, math.radians(degrees))
    detection = bm.detect_bone_map(rig.names, rig.parents, heads, tails)
    assert detection.complete, detection.describe()
    for role, bone in rig.expected.items():
        assert detection.bone_map.bones.get(role) == bone, role
    assert detection.facing.evidence == "toes"
    # the yaw turns it back exactly (the toes of this rig point straight ahead)
    assert math.remainder(detection.yaw + math.radians(degrees), 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )
    if degrees:
        assert "turned" in detection.describe()


def test_a_vrm_facing_plus_y_has_its_right_leg_on_the_right():
    # The hierarchy walk alone (no names) on a rig facing +Y: +X is its right.
    rig = humanoid("unnamed", "A")
    heads, tails = _turned(rig, math.pi)
    detection = bm.detect_bone_map(rig.names, rig.parents, heads, tails)
    assert detection.yaw == pytest.approx(math.pi)
    thigh_l = rig.names.index(detection.bone_map.bones["thigh.L"])
    assert heads[thigh_l, 0] < 0  # facing +Y, the character's left is -X
    assert detection.bone_map.bones["thigh.L"] == rig.expected["thigh.L"]


def _swapped(name: str) -> str:
    return name.replace("_L_", "_T_").replace("_R_", "_L_").replace("_T_", "_R_")


def test_names_that_say_left_but_sit_right_are_refused_with_the_bones():
    rig = humanoid("vrm", "T")
    names = [_swapped(n) for n in rig.names]
    with pytest.raises(bm.BoneMapError) as error:
        bm.detect_bone_map(names, rig.parents, rig.heads, rig.tails)
    message = str(error.value)
    assert "thigh.L 'J_Bip_L_UpperLeg' at x -0.090" in message
    assert "thigh.R 'J_Bip_R_UpperLeg' at x +0.090" in message
    assert "by the toes" in message and "--bone-map" in message


def test_the_same_names_on_a_rig_facing_plus_y_are_right():
    # mirrored positions with the toes pointing +Y: the names are right, the rig is turned
    rig = humanoid("vrm", "T")
    heads, tails = _turned(rig, math.pi)
    detection = bm.detect_bone_map(rig.names, rig.parents, heads, tails)
    assert detection.bone_map.kind == "vrm" and detection.yaw == pytest.approx(math.pi)
    bm.check_sides(detection.bone_map, rig.names, fc.turn(heads, detection.yaw))


def test_without_toes_the_named_sides_give_the_facing():
    rig = humanoid("vrm", "T")
    keep = [i for i, n in enumerate(rig.names) if "ToeBase" not in n]
    index = {old: new for new, old in enumerate(keep)}
    parents = [index.get(rig.parents[i], -1) for i in keep]
    names = [rig.names[i] for i in keep]
    heads = fc.turn(rig.heads[keep], math.pi)
    roles = {r: names.index(b) for r, b in rig.expected.items() if b in names}
    facing = fc.estimate_facing(parents, heads, roles)
    assert facing.evidence == "sides" and facing.yaw == pytest.approx(math.pi)
    np.testing.assert_allclose(facing.forward, [0, 1, 0], atol=1e-12)


def test_a_heel_bone_behind_the_ankle_does_not_turn_the_rig():
    # Rigify's metarig hangs heel.02 from the foot, behind the ankle, on the floor.
    rig = humanoid("vrm", "T")
    names = [*rig.names, "heel.L", "heel.R"]
    feet = [rig.names.index("J_Bip_L_Foot"), rig.names.index("J_Bip_R_Foot")]
    parents = [*rig.parents, *feet]
    heel = rig.heads[feet] + np.array([0.0, 0.06, -0.08])
    heads = np.vstack([rig.heads, heel])
    roles = {r: names.index(b) for r, b in rig.expected.items()}
    assert fc.estimate_facing(parents, heads, roles).yaw == 0.0
    assert fc.estimate_facing(parents, heads).yaw == 0.0


def test_yaws_snap_to_quarter_turns_only_when_close():
    assert fc.yaw_to_face_minus_y(np.array([0.1, 1.0, 0])) == pytest.approx(math.pi)
    assert fc.yaw_to_face_minus_y(np.array([0.0, -1.0, 0])) == 0.0
    assert fc.yaw_to_face_minus_y(np.array([1.0, 0.0, 0])) == pytest.approx(-math.pi / 2)
    tilted = fc.yaw_to_face_minus_y(np.array([1.0, -1.0, 0]))  # 45 degrees: kept
    assert tilted == pytest.approx(-math.pi / 4)


def test_a_stick_has_the_default_facing():
    heads = np.array([[0, 0, i] for i in range(3)], float)
    facing = fc.estimate_facing([-1, 0, 1], heads)
    assert facing.evidence == "default" and facing.yaw == 0.0


def test_the_turn_composes_with_the_object_rotation():
    from lucy_live.addon.core.character_frame import CharacterFrame
    from lucy_live.common import rotation_arrays as quat

    rig = humanoid("mixamo", "T", fbx=True)  # the object turned 90 degrees about X, 0.01
    heads = rig.heads.copy()
    heads[:, [0, 2]] *= -1  # turned half round its up (local Y): the rig now faces +Y
    frame = CharacterFrame.from_matrix(rig.object_matrix)
    facing = fc.estimate_facing(rig.parents, frame.points_to_character(heads))
    assert facing.yaw == pytest.approx(math.pi)
    turned = frame.turned(facing.yaw)
    character = turned.points_to_character(heads)
    np.testing.assert_allclose(turned.points_to_armature(character), heads, atol=1e-9)
    toe, foot = (rig.names.index(f"mixamorig:Left{n}") for n in ("ToeBase", "Foot"))
    assert character[toe, 1] < character[foot, 1]  # the toes now point -Y
    assert character[rig.names.index("mixamorig:LeftUpLeg"), 0] > 0  # its left at +X
    # a change from rest in the character frame maps back as the same turn of the bone
    delta = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.4)
    rest = quat.from_axis_angle(np.array([0.0, 1, 0]), 0.3)
    in_character = quat.multiply(delta, turned.orientations_to_character(rest))
    back = quat.multiply(turned.deltas_to_armature(delta), rest)
    np.testing.assert_allclose(quat.multiply(turned.rotation, back), in_character, atol=1e-12)
    assert frame.turned(0.0) is frame


def test_feet_without_toe_joints_give_no_toe_evidence():
    # CMU's DAZ conversion as Blender imports it: each foot ends in an end site (no toe
    # bone), the knee bent forward of the ankle; the named sides must decide.
    rig = humanoid("vrm", "T")
    keep = [i for i, n in enumerate(rig.names) if "ToeBase" not in n]
    index = {old: new for new, old in enumerate(keep)}
    parents = [index.get(rig.parents[i], -1) for i in keep]
    heads = rig.heads[keep].copy()
    names = [rig.names[i] for i in keep]
    for side in "LR":
        heads[names.index(f"J_Bip_{side}_Foot"), 1] = 0.05  # the ankle behind the knee
    assert fc.estimate_facing(parents, heads).evidence == "default"
    roles = {r: names.index(b) for r, b in rig.expected.items() if b in names}
    facing = fc.estimate_facing(parents, heads, roles)
    assert facing.evidence == "sides" and facing.yaw == 0.0


def _foot_mesh(heads, ankle, forward, reach=0.18, heel=0.06):
    """Vertices of a foot-shaped box below ``ankle``: from the heel to the toe tip."""
    side = np.cross([0.0, 0.0, 1.0], forward)
    points = []
    for along in np.linspace(-heel, reach, 12):
        for across in (-0.04, 0.04):
            for z in (0.0, 0.05):
                points.append(ankle * [1, 1, 0] + along * forward + across * side + [0, 0, z])
    return np.array(points)


@pytest.mark.parametrize("degrees", [0, 180])
def test_without_toe_joints_the_mesh_feet_give_the_facing(degrees):
    rig = humanoid("vrm", "T")
    keep = [i for i, n in enumerate(rig.names) if "ToeBase" not in n]
    index = {old: new for new, old in enumerate(keep)}
    parents = [index.get(rig.parents[i], -1) for i in keep]
    names = [rig.names[i] for i in keep]
    yaw = math.radians(degrees)
    heads = fc.turn(rig.heads[keep], yaw)
    roles = {r: names.index(b) for r, b in rig.expected.items() if b in names}
    forward = fc.turn(np.array([0.0, -1.0, 0.0]), yaw)
    surface = np.vstack([_foot_mesh(heads, heads[roles[f"foot.{s}"]], forward) for s in "LR"])
    # names mirrored on purpose: the mesh, not the names, must decide
    swapped = {
        r.replace(".L", ".T").replace(".R", ".L").replace(".T", ".R"): b for r, b in roles.items()
    }
    facing = fc.estimate_facing(parents, heads, swapped, surface)
    assert facing.evidence == "mesh"
    assert math.remainder(facing.yaw + yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert fc.estimate_facing(parents, heads, swapped).evidence == "sides"


def test_a_turned_frame_maps_the_same_channels_live_and_baked():
    """The live path (one frame on floats) and the bake (numpy over N frames) turn a
    pose back into a rig that stands facing +Y the same way."""
    import dataclasses

    from lucy_live.addon.core.character import Character
    from lucy_live.addon.core.character_frame import CharacterFrame
    from lucy_live.addon.core.profile import PerformerProfile
    from lucy_live.addon.core.retarget import Retargeter
    from lucy_live.addon.core.rig_channels import build_channel_plan, channels, channels_one
    from lucy_live.bridge.performers import open_performer
    from lucy_live.common import rotation_arrays as quat
    from lucy_live.common.body import SensorSamples
    from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

    lucy = Character.from_layout(LUCY_LAYOUT)
    performer = open_performer("sim://clap?height=1.7&seed=2")
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = SensorSamples.coerce(performer.sample(np.arange(60) / performer.rate_hz))
    pose = Retargeter(profile, lucy).solve(samples)
    turned = dataclasses.replace(lucy, frame=CharacterFrame().turned(math.pi))
    pose = type(pose)(
        turned, pose.rotations, pose.hips_position, pose.ik_targets, pose.ik_poles, pose.planted
    )
    rest = np.zeros((len(lucy.bone_names), 4, 4))
    rest[:, :3, :3] = quat.to_matrix(lucy.rest_orientations)
    rest[:, :3, 3] = lucy.rest_heads
    rest[:, 3, 3] = 1.0
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    plan = build_channel_plan(turned, lucy.bone_names, rest, lucy.parents, deform, "fk")
    rotation, location = channels(plan, pose)
    previous = None
    for i in range(len(pose)):
        one = type(pose)(
            turned,
            pose.rotations[i : i + 1],
            pose.hips_position[i : i + 1],
            pose.ik_targets[i : i + 1],
            pose.ik_poles[i : i + 1],
            pose.planted[i : i + 1],
        )
        one_rotation, one_location = channels_one(plan, one, previous)
        previous = one_rotation
        np.testing.assert_allclose(one_rotation[0], rotation[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(one_location[0], location[i], rtol=0, atol=1e-9)
    assert np.ptp(rotation, axis=0).max() > 0.05  # the pose really moves
