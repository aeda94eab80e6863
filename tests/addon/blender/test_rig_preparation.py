"""One preparation of a rig for the bake and the live session."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytestmark = pytest.mark.blender


@pytest.fixture
def lucy_profile(ext_module):
    performer = ext_module("bridge.performers").open_performer("sim://calisthenics?height=1.70")
    return ext_module("addon.core.profile").PerformerProfile.from_dict(performer.calibration())


def test_the_prepared_rig_holds_everything_to_drive_it(lucy_rig, lucy_profile, ext_module):
    preparation = ext_module("addon.blender.rig_preparation")
    methods = ext_module("addon.core.methods")
    retarget = ext_module("addon.core.retarget")
    prepared = preparation.prepare_rig(lucy_rig, lucy_profile, None, "tables", "ik")
    assert prepared.method is methods.RetargetMethod.TABLES
    assert prepared.target is methods.DriveTarget.IK
    assert isinstance(prepared.solver, retarget.Retargeter)
    rig = prepared.rig
    assert rig.arm_name == lucy_rig.name
    assert rig.ik_fk_controls == ("hand_ik.L", "hand_ik.R", "foot_ik.L", "foot_ik.R")
    assert {"spine", "hand.L"} <= rig.deform
    assert rig.channel_plan.names == rig.arrays.names
    with pytest.raises(dataclasses.FrozenInstanceError):
        prepared.solver = None
    naive = preparation.prepare_rig(lucy_rig, lucy_profile, None, "naive", "fk")
    assert isinstance(naive.solver, retarget.NaiveRetargeter)
    # FK keys every deform bone's rotation; IK leaves the limbs to Blender's constraints.
    assert len(naive.channel_plan.rotated) > len(prepared.channel_plan.rotated)


def test_driving_sets_the_switches_and_rotation_modes(lucy_rig, lucy_profile, ext_module):
    preparation = ext_module("addon.blender.rig_preparation")
    ik_fk = ext_module("rigs.lucy_layout").IK_FK_PROPERTY
    for pose_bone in lucy_rig.pose.bones:
        pose_bone.rotation_mode = "XYZ"
    prepared = preparation.prepare_rig(lucy_rig, lucy_profile, None, "tables", "fk")
    preparation.set_ik_fk_switches(lucy_rig, prepared.rig)
    preparation.use_quaternion_rotation(lucy_rig)
    assert [lucy_rig.pose.bones[c][ik_fk] for c in prepared.rig.ik_fk_controls] == [0.0] * 4
    assert {pb.rotation_mode for pb in lucy_rig.pose.bones} == {"QUATERNION"}


def test_a_rig_without_ik_controls_cannot_be_driven_ik(bpy, empty_scene, ext_module):
    preparation = ext_module("addon.blender.rig_preparation")
    rig_channels = ext_module("addon.core.rig_channels")
    bpy.ops.preferences.addon_enable(module="rigify")  # its metarig: a rig without IK controls
    try:
        bpy.ops.object.armature_human_metarig_add()
        metarig = bpy.context.object
        with pytest.raises(rig_channels.ChannelPlanError, match="hand_ik"):
            preparation.plan_rig(metarig, "ik")
        plan = preparation.plan_rig(metarig, "fk")
    finally:
        bpy.ops.preferences.addon_disable(module="rigify")
    assert plan.ik_fk_controls == ()


def test_the_live_session_drives_with_the_bakes_preparation(
    bpy, lucy_rig, lucy_profile, ext_module
):
    preparation = ext_module("addon.blender.rig_preparation")
    live = ext_module("addon.blender.live_session")
    session = live.LiveSession(lucy_rig.name, lucy_profile, target="fk")
    session.tick(bpy.context.scene)  # prepares the rig (no frames: nothing applied)
    prepared = preparation.prepare_rig(lucy_rig, lucy_profile, None, "tables", "fk")
    solver = session.retargeter()  # the session's solver, prepared the same way
    assert type(solver) is type(prepared.solver)
    np.testing.assert_array_equal(solver.character.rest_heads, prepared.solver.character.rest_heads)
    ik_fk = ext_module("rigs.lucy_layout").IK_FK_PROPERTY
    assert lucy_rig.pose.bones["hand_ik.L"][ik_fk] == 0.0
