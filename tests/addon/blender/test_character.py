"""The Blender adapter reads the same character description the pure tests build."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender


def test_lucy_rig_gives_the_layouts_character(bpy, lucy_rig, ext_module):
    adapter = ext_module("addon.blender.character")
    core_character = ext_module("addon.core.character")
    layout = ext_module("rigs.lucy_layout").LUCY_LAYOUT
    from_rig = adapter.character_from_armature(lucy_rig)
    from_layout = core_character.Character.from_layout(layout)
    assert set(from_rig.roles) == set(from_layout.roles)
    for role in from_layout.roles:
        np.testing.assert_allclose(from_rig.head(role), from_layout.head(role), atol=1e-5)
    for side in "LR":
        assert from_rig.upper_arm(side) == pytest.approx(from_layout.upper_arm(side), abs=1e-5)
        assert from_rig.thigh(side) == pytest.approx(from_layout.thigh(side), abs=1e-5)
    assert set(from_rig.landmark_names) == set(from_layout.landmark_names)
    for name in from_layout.landmark_names:
        np.testing.assert_allclose(from_rig.landmark(name), from_layout.landmark(name), atol=1e-5)
    # Blender's own bone matrices and the layout's head/tail/roll agree.
    quat = ext_module("common.rotation_arrays")
    for role, index in from_layout.roles.items():
        a = from_layout.rest_orientations[index]
        b = from_rig.rest_orientations[from_rig.roles[role]]
        assert np.degrees(quat.angle_between(a, b)) < 0.01, role


def test_the_current_pose_does_not_change_the_description(bpy, lucy_rig, ext_module):
    adapter = ext_module("addon.blender.character")
    rest = adapter.character_from_armature(lucy_rig)
    for pb in lucy_rig.pose.bones:
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = (0.9, 0.3, 0.2, 0.1)
    lucy_rig.pose.bones["root"].location = (0.4, 0.2, 0.1)
    bpy.context.view_layer.update()
    posed = adapter.character_from_armature(lucy_rig)
    np.testing.assert_allclose(posed.rest_heads, rest.rest_heads, atol=1e-9)
    np.testing.assert_allclose(posed.landmark_rest, rest.landmark_rest, atol=1e-9)


def test_a_missing_role_is_named(bpy, lucy_rig, ext_module):
    adapter = ext_module("addon.blender.character")
    core_character = ext_module("addon.core.character")
    with pytest.raises(core_character.CharacterError, match="no bone for role 'neck'"):
        adapter.character_from_armature(lucy_rig, bone_map={"neck": "Neck_01"})


def test_lucy_rig_carries_the_body_her_bone_meshes_give(bpy, lucy_rig, ext_module):
    """Her pelvis, lower back, ribcage and femurs as body volumes, read off the meshes
    parented to her bones: the same volumes her layout's meshes give (what the quality
    bench drives her with)."""
    adapter = ext_module("addon.blender.character")
    core_character = ext_module("addon.core.character")
    layout = ext_module("rigs.lucy_layout").LUCY_LAYOUT
    meshes = ext_module("rigs.bone_meshes").build_bone_meshes(layout)
    from_rig = adapter.character_from_armature(lucy_rig)
    parts = {name: mesh.vertex_array() for name, mesh in meshes.items()}
    from_layout = core_character.Character.from_layout(layout).with_body(parts)
    assert [v.bone for v in from_rig.body_volumes] == [
        "hips",
        "spine",
        "chest",
        "thigh.L",
        "thigh.R",
    ]
    for got, want in zip(from_rig.body_volumes, from_layout.body_volumes, strict=True):
        np.testing.assert_allclose(got.radii, want.radii, atol=1e-4)
        np.testing.assert_allclose(got.start, want.start, atol=1e-4)
        assert got.length == pytest.approx(want.length, abs=1e-4)
    chest = from_rig.body_volumes[2]
    widest = chest.radii.max(axis=0)  # (across, front-back) at the widest stations
    assert 0.05 < widest[1] < widest[0] < 0.12  # a ribcage, wider than deep
    assert chest.radii[-1, 0] < chest.radii[0, 0]  # narrower at the top than at the bottom
