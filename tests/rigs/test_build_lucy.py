"""The Lucy rig as `lucy build-rig` writes it, opened in the real bpy module."""

from __future__ import annotations

import numpy as np
import pytest

from ..conftest import run_lucy
from .lucy_names import CONTROLS, DEFORM_BONES, LANDMARKS

pytestmark = pytest.mark.blender


@pytest.fixture
def rig(bpy, lucy_ext, built_rig_file):
    bpy.ops.wm.open_mainfile(filepath=str(built_rig_file))
    return bpy.data.objects["Lucy"]


def _evaluate(bpy, rig):
    rig.update_tag()
    bpy.context.view_layer.update()


def test_bones_and_controls(rig):
    bones = rig.data.bones
    assert {b.name for b in bones if b.use_deform} == set(DEFORM_BONES)
    assert {b.name for b in bones if not b.use_deform} == set(CONTROLS)
    assert bones["forearm.L"].parent.name == "upper_arm.L"
    assert bones["hand_ik.L"].parent.name == "root"
    assert {c.name for c in rig.data.collections} == {"Deform", "Fingers", "Controls"}


def test_proportions_in_blender(rig):
    bones = rig.data.bones
    ratio = bones["upper_arm.L"].length / bones["thigh.L"].length
    assert 0.80 <= ratio <= 0.92
    assert bones["upper_arm.R"].length == pytest.approx(0.230, abs=1e-5)


@pytest.mark.parametrize(
    ("tip", "target", "pole"),
    [
        (f"{b}.{s}", f"{t}.{s}", f"{p}.{s}")
        for s in "LR"
        for b, t, p in (("forearm", "hand_ik", "elbow_pole"), ("shin", "foot_ik", "knee_pole"))
    ],
)
def test_ik_constraints(rig, tip, target, pole):
    ik = rig.pose.bones[tip].constraints["IK"]
    assert ik.type == "IK" and ik.chain_count == 2
    assert (ik.target, ik.subtarget) == (rig, target)
    assert (ik.pole_target, ik.pole_subtarget) == (rig, pole)
    driver = rig.animation_data.drivers.find(f'pose.bones["{tip}"].constraints["IK"].influence')
    assert driver is not None
    assert driver.driver.variables[0].targets[0].data_path == f'pose.bones["{target}"]["ik_fk"]'


def test_rest_pose_is_unchanged_by_the_ik(bpy, rig):
    _evaluate(bpy, rig)
    for pb in rig.pose.bones:
        bone = rig.data.bones[pb.name]
        assert (pb.head - bone.head_local).length < 1e-4, pb.name
        assert (pb.tail - bone.tail_local).length < 1e-4, pb.name


def test_ik_reaches_a_target_and_fk_switch_releases_it(bpy, rig):
    from mathutils import Vector

    control = rig.pose.bones["hand_ik.L"]
    rest_wrist = rig.data.bones["forearm.L"].tail_local.copy()
    target = rest_wrist + Vector((0.02, -0.12, 0.15))  # hand raised forward: reachable
    # pose location is in the control's rest frame (its parent, root, is at rest)
    control.location = rig.data.bones["hand_ik.L"].matrix_local.to_3x3().inverted() @ (
        target - rest_wrist
    )
    _evaluate(bpy, rig)
    forearm = rig.pose.bones["forearm.L"]
    assert (forearm.tail - target).length < 1e-3
    # the elbow stays on the pole's side (behind the arm), in the plane through the pole:
    # the rule the core's analytic IK follows, so the two agree
    assert rig.pose.bones["upper_arm.L"].tail.y > rig.data.bones["upper_arm.L"].head_local.y
    shoulder = np.array(rig.pose.bones["upper_arm.L"].head)
    axis = np.array(target) - shoulder
    normal = np.cross(axis, np.array(rig.pose.bones["elbow_pole.L"].head) - shoulder)
    elbow = np.array(rig.pose.bones["forearm.L"].head) - shoulder
    assert abs(np.dot(elbow, normal / np.linalg.norm(normal))) < 1e-4
    control["ik_fk"] = 0.0
    _evaluate(bpy, rig)
    assert (forearm.tail - rest_wrist).length < 1e-4


def test_landmarks_are_parented_empties_in_place(bpy, rig, ext_module):
    _evaluate(bpy, rig)
    for spec in ext_module("rigs.lucy_layout").LUCY_LAYOUT.landmarks:
        empty = bpy.data.objects[spec.name]
        assert empty.type == "EMPTY"
        assert (empty.parent, empty.parent_type, empty.parent_bone) == (rig, "BONE", spec.bone)
        assert np.allclose(empty.matrix_world.translation, spec.position, atol=1e-5)
    assert {o.name for o in bpy.data.objects if o.name.startswith("LM-")} == set(LANDMARKS)


def test_bone_meshes_are_rigid_children_with_bone_material(bpy, rig):
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    assert {o.parent_bone for o in meshes} == set(DEFORM_BONES)
    faces = sum(len(o.data.polygons) for o in meshes)
    assert 4000 <= faces <= 6000
    for obj in meshes:
        assert obj.parent == rig and obj.parent_type == "BONE"
        assert obj.data.materials[0].name == "Lucy bone"
        assert not obj.vertex_groups  # rigid: no skin weights


def test_standing_height_and_soles(bpy, rig):
    _evaluate(bpy, rig)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    zs = []
    for obj in bpy.data.objects:
        if obj.type == "MESH":
            evaluated = obj.evaluated_get(depsgraph)
            matrix = np.array(evaluated.matrix_world)
            co = np.empty(len(evaluated.data.vertices) * 3)
            evaluated.data.vertices.foreach_get("co", co)
            co = co.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
            zs.append(co[:, 2])
    zs = np.concatenate(zs)
    assert abs(zs.min()) < 1e-5  # soles on Z = 0
    assert 1.03 <= zs.max() <= 1.07  # about 1.05 m tall


def test_meshes_follow_their_bones(bpy, rig):
    rig.pose.bones["hand_ik.L"]["ik_fk"] = 0.0
    rig.pose.bones["upper_arm.L"].rotation_quaternion = (0.7071068, 0.7071068, 0.0, 0.0)
    _evaluate(bpy, rig)
    humerus = bpy.data.objects["BONE-upper_arm.L"]
    bone = rig.pose.bones["upper_arm.L"]
    # the mesh moves with the bone: its local frame is the bone's pose frame
    expected = (
        rig.matrix_world @ bone.matrix @ rig.data.bones["upper_arm.L"].matrix_local.inverted()
    )
    assert np.allclose(np.array(humerus.matrix_world), np.array(expected), atol=1e-5)


def test_build_is_deterministic(bpy, lucy_ext, tmp_path, built_rig_file):
    again = tmp_path / "again.blend"
    assert run_lucy("build-rig", "--out", str(again)).returncode == 0

    def snapshot(path):
        bpy.ops.wm.open_mainfile(filepath=str(path))
        rig = bpy.data.objects["Lucy"]
        bones = [
            (b.name, tuple(b.head_local), tuple(b.tail_local), tuple(b.z_axis))
            for b in rig.data.bones
        ]
        meshes = {}
        for obj in bpy.data.objects:
            if obj.type == "MESH":
                co = np.empty(len(obj.data.vertices) * 3)
                obj.data.vertices.foreach_get("co", co)
                meshes[obj.name] = co
        return bones, meshes

    bones_a, meshes_a = snapshot(built_rig_file)
    bones_b, meshes_b = snapshot(again)
    assert bones_a == bones_b
    assert meshes_a.keys() == meshes_b.keys()
    assert all(np.array_equal(meshes_a[k], meshes_b[k]) for k in meshes_a)


def test_build_rig_refuses_a_bad_output_name(tmp_path):
    result = run_lucy("build-rig", "--out", str(tmp_path / "lucy.txt"))
    assert result.returncode == 2
    assert "expected FILE.blend" in result.stderr
