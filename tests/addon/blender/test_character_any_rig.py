"""The adapter on armatures that are not Lucy: mesh surfaces, units, missing roles."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ...conftest import mocap_clip_or_skip
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender


def _head_sphere(bpy, arm, centre, radius):
    """A UV sphere skinned to the armature (an Armature modifier, as a real character)."""
    import bmesh

    mesh = bpy.data.meshes.new("head")
    shape = bmesh.new()
    bmesh.ops.create_uvsphere(shape, u_segments=32, v_segments=16, radius=radius)
    shape.to_mesh(mesh)
    shape.free()
    obj = bpy.data.objects.new("head", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = centre
    modifier = obj.modifiers.new("Armature", "ARMATURE")
    modifier.object = arm
    return obj


def test_landmarks_go_onto_the_mesh_surface(bpy, empty_scene, ext_module):
    rig = humanoid("vrm", "T")
    arm = build_armature(bpy, "vrm", rig)
    adapter = ext_module("addon.blender.character")
    bare = adapter.character_from_armature(arm)
    centre, radius = (0.0, -0.02, 1.67), 0.115
    _head_sphere(bpy, arm, centre, radius)  # placed by its location alone, not yet evaluated
    skinned = adapter.character_from_armature(arm)
    top = skinned.landmark("LM-head_top")
    face = skinned.landmark("LM-face")
    # on the sphere (a 32x16 UV sphere's vertices), not where the bones alone put them
    assert top[2] == pytest.approx(centre[2] + radius, abs=0.002)
    assert np.linalg.norm(face - centre) == pytest.approx(radius, abs=0.01)
    assert abs(bare.landmark("LM-face")[1] - face[1]) > 0.005


def test_an_fbx_style_armature_is_read_in_metres_z_up(bpy, empty_scene, ext_module):
    rig = humanoid("mixamo", "T", fbx=True)
    arm = build_armature(bpy, "mixamo", rig)
    character = ext_module("addon.blender.character").character_from_armature(arm)
    assert character.frame.scale == pytest.approx(0.01)
    assert character.height == pytest.approx(1.80, abs=0.01)
    np.testing.assert_allclose(
        character.head("hand.L"),
        rig.world(rig.heads[rig.names.index("mixamorig:LeftHand")]),
        atol=1e-6,
    )
    assert min(character.landmark("LM-sole.L")[2], character.landmark("LM-sole.R")[2]) == 0.0


def test_a_rig_without_a_body_names_what_is_missing(bpy, empty_scene, ext_module):
    arm = bpy.data.objects.new("stick", bpy.data.armatures.new("stick"))
    empty_scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    for i in range(3):
        bone = arm.data.edit_bones.new(f"b{i}")
        bone.head, bone.tail = (0, 0, i), (0, 0, i + 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    error = ext_module("addon.core.character").CharacterError
    with pytest.raises(error, match=r"no bone for role 'hips'.*Lucy tab.*--bone-map"):
        ext_module("addon.blender.character").character_from_armature(arm)


def test_the_bake_warns_about_centimetres_and_driven_bones(bpy, empty_scene, ext_module, tmp_path):
    take = tmp_path / "clap.take"
    recorded = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--source",
            "sim://clap",
            "--out",
            str(take),
            "--seconds",
            "0.5",
            "--quiet-network",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert recorded.returncode == 0, recorded.stderr
    arm = build_armature(bpy, "unreal", humanoid("unreal", "A"))
    arm.scale = (100.0, 100.0, 100.0)  # as if imported in centimetres at scale 1
    arm.pose.bones["head"].constraints.new("COPY_ROTATION")
    messages = []
    bake = ext_module("addon.blender.bake")
    bake.bake_take(
        take,
        arm,
        empty_scene,
        bake.BakeOptions(target="fk", start_frame=1),  # a time-of-day take
        report=lambda level, text: messages.append((level, text)),
    )
    warnings = [text for level, text in messages if level == "WARNING"]
    assert any("stands 175.28 m tall" in w and "scale the object by 0.01" in w for w in warnings)
    assert any("constraints drive 1 mapped bone(s) (head" in w for w in warnings)


@pytest.mark.parametrize(
    ("clip", "kind"),
    [
        ("cmu_daz/14_05.bvh", "bvh_daz"),
        ("cmu_mb2/13_14.bvh", "bvh_cmu"),
        ("cmu_max/14_14_short.bvh", "bvh_cmu_max"),
    ],
)
def test_each_cmu_conversion_as_blenders_importer_names_it(
    bpy, empty_scene, ext_module, clip, kind
):
    bpy.ops.import_anim.bvh(filepath=str(mocap_clip_or_skip(clip)))
    arm = bpy.context.object
    adapter = ext_module("addon.blender.character")
    detection = adapter.detect_armature_bone_map(arm)
    assert detection.bone_map.kind == kind
    assert detection.complete, detection.describe()
    assert all(how == "name" for how in detection.found_by.values())
    # names ignored, the walk finds the same body (the 3ds Max one hangs its arms
    # straight down, the others rest in a T-pose)
    skeleton = adapter.rest_skeleton(arm)
    walked = ext_module("addon.core.bone_map").map_by_hierarchy(
        skeleton.parents, skeleton.heads, skeleton.tails
    )
    for role in ext_module("addon.core.character").REQUIRED_ROLES:
        assert skeleton.names[walked[role]] == detection.bone_map.bones[role], role


def test_a_skinned_mesh_gives_each_body_part_the_vertices_its_bones_weigh_most(
    bpy, empty_scene, ext_module
):
    """A box around the hips weighted to the hips bone, and a cylinder down the left
    thigh weighted to the thigh, give the character a pelvis and a thigh volume of
    their sizes; a part with no mesh gets none."""
    import bmesh

    rig = humanoid("vrm", "T")
    arm = build_armature(bpy, "vrm", rig)
    adapter = ext_module("addon.blender.character")
    assert adapter.character_from_armature(arm).body_volumes == ()
    bare = adapter.character_from_armature(arm)
    hips_bone = bare.bone_names[bare.roles["hips"]]
    thigh_bone = bare.bone_names[bare.roles["thigh.L"]]
    hip, knee = bare.head("thigh.L"), bare.head("shin.L")
    mesh = bpy.data.meshes.new("body")
    shape = bmesh.new()
    bmesh.ops.create_cube(shape, size=1.0)
    for v in shape.verts:  # a box 0.30 wide, 0.20 deep around the hips
        v.co = (v.co.x * 0.30, v.co.y * 0.20, v.co.z * 0.15 + bare.head("hips")[2] + 0.05)
    box = len(shape.verts)
    bmesh.ops.create_cone(shape, cap_ends=True, segments=16, radius1=0.06, radius2=0.06, depth=0.3)
    for v in shape.verts[box:]:
        v.co = (v.co.x + hip[0], v.co.y, v.co.z + 0.5 * (hip[2] + knee[2]))
    shape.to_mesh(mesh)
    shape.free()
    obj = bpy.data.objects.new("body", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.modifiers.new("Armature", "ARMATURE").object = arm
    hips_group = obj.vertex_groups.new(name=hips_bone)
    thigh_group = obj.vertex_groups.new(name=thigh_bone)
    hips_group.add(list(range(box)), 1.0, "REPLACE")
    thigh_group.add(list(range(box, len(mesh.vertices))), 0.9, "REPLACE")
    hips_group.add(list(range(box, len(mesh.vertices))), 0.1, "ADD")  # lighter: not the carrier
    character = adapter.character_from_armature(arm)
    volumes = {v.bone: v for v in character.body_volumes}
    assert set(volumes) == {hips_bone, thigh_bone}
    assert volumes[hips_bone].radii[:, 0].max() == pytest.approx(0.15, abs=0.01)  # half width
    assert volumes[hips_bone].radii[:, 1].max() == pytest.approx(0.10, abs=0.01)  # half depth
    assert volumes[thigh_bone].radii.max() == pytest.approx(0.06, abs=0.01)
