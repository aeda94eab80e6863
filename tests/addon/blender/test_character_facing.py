"""Rigs that do not stand as the core expects: facing +Y (a VRM 0.x after Blender's glTF
import, identity object rotation), names mirrored, tails an importer made up, and the
VRM humanoid the VRM add-on keeps on the armature."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from ...bridge_record import UNTIL_ENDED_S, record_take, run_one_performer_bridge, stream_until
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender

FPS = 60


def _turned(rig, yaw: float):
    """``rig`` with its bones turned ``yaw`` about +Z (the object left as it is)."""
    c, s = math.cos(yaw), math.sin(yaw)
    m = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return dataclasses.replace(
        rig, heads=rig.heads @ m.T, tails=rig.tails @ m.T, z_hints=rig.z_hints @ m.T
    )


@pytest.fixture(scope="module")
def clap_take(tmp_path_factory):
    take = tmp_path_factory.mktemp("facing") / "clap.take"
    record_take("sim://clap?height=1.70&speed=max", take, 3, timeout=120)
    return take


def _bone_heads(arm) -> np.ndarray:
    return np.array([tuple(arm.matrix_world @ pb.head) for pb in arm.pose.bones])


@pytest.mark.parametrize("kind", ["vrm", "unnamed"])
def test_a_rig_facing_plus_y_is_read_and_baked_turned(
    bpy, empty_scene, ext_module, clap_take, kind
):
    rig = humanoid(kind, "T")
    front = build_armature(bpy, "front", rig)
    back = build_armature(bpy, "back", _turned(rig, math.pi))
    adapter = ext_module("addon.blender.character")
    detection = adapter.detect_armature_bone_map(back)
    assert detection.complete, detection.describe()
    assert detection.yaw == pytest.approx(math.pi)
    for role, bone in rig.expected.items():
        assert detection.bone_map.bones.get(role) == bone, role
    character = adapter.character_from_armature(back)
    straight = adapter.character_from_armature(front)
    # read turned: the same description as the rig that faces -Y
    for role in ("thigh.L", "hand.L", "toe.R", "head"):
        np.testing.assert_allclose(character.head(role), straight.head(role), atol=1e-6)
    assert character.head("thigh.L")[0] > 0  # the character's left at +X
    assert straight.frame.is_identity and not character.frame.is_identity
    # baked: every bone where the straight rig's is, turned half round
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target="fk", fps=FPS, start_frame=1)
    for arm in (front, back):
        bake.bake_take(clap_take, arm, empty_scene, options, report=lambda *_: None)
    worst = 0.0
    for frame in (1, 40, 90, 150):
        empty_scene.frame_set(frame)
        expected = _bone_heads(front) * np.array([-1.0, -1.0, 1.0])
        worst = max(worst, float(np.abs(_bone_heads(back) - expected).max()))
    assert worst < 1e-4, f"{worst * 1000:.2f} mm off the turned pose"
    # and the pose does move (the check above is not trivially met)
    empty_scene.frame_set(1)
    first = _bone_heads(front)
    empty_scene.frame_set(90)
    assert np.abs(_bone_heads(front) - first).max() > 0.05


def _swapped(name: str) -> str:
    return name.replace("_L_", "_T_").replace("_R_", "_L_").replace("_T_", "_R_")


def test_names_that_say_left_on_the_right_are_refused(bpy, empty_scene, ext_module):
    rig = humanoid("vrm", "A")
    rig = dataclasses.replace(rig, names=tuple(_swapped(n) for n in rig.names))
    arm = build_armature(bpy, "mirrored", rig)
    error = ext_module("addon.core.character").CharacterError
    with pytest.raises(error, match=r"armature 'mirrored': .*thigh.L 'J_Bip_L_UpperLeg' at x -"):
        ext_module("addon.blender.character").character_from_armature(arm)


def test_tails_an_importer_made_up_do_not_make_a_giant(bpy, empty_scene, ext_module):
    rig = humanoid("unnamed", "A")
    tails = rig.tails.copy()
    top = int(np.argmax(tails[:, 2]))
    tails[top] = rig.heads[top] + (0, 0, 21.0 - rig.heads[top, 2])  # a head tail 21 m up
    for role in ("thigh.L", "shin.L", "thigh.R", "shin.R"):
        b = rig.names.index(rig.expected[role])
        axis = (tails[b] - rig.heads[b]) / np.linalg.norm(tails[b] - rig.heads[b])
        tails[b] = rig.heads[b] + axis * 42.0  # leg tails 41 m below the floor
    arm = build_armature(bpy, "gltf", dataclasses.replace(rig, tails=tails))
    assert max(b.tail_local.z for b in arm.data.bones) > 20
    character = ext_module("addon.blender.character").character_from_armature(arm)
    assert 1.7 < character.height < 1.9, character.height
    soles = [character.landmark(f"LM-sole.{s}")[2] for s in "LR"]
    assert min(soles) == pytest.approx(0.0, abs=0.02)
    assert character.rest_tails[:, 2].min() > -0.05


# --------------------------------------------------------------------------------------
# The VRM add-on (VRM-Addon-for-Blender) keeps the humanoid it imported on the armature
# data; it cannot be installed here, so its data layout (the property paths it documents)
# is registered for the test and filled as its importer fills it.
def _register_vrm_layout(bpy, vrm1_names):
    props = bpy.props
    classes = []

    def group(name, fields):
        cls = type(name, (bpy.types.PropertyGroup,), {"__annotations__": fields})
        bpy.utils.register_class(cls)
        classes.append(cls)
        return cls

    node = group("TestVrmNode", {"bone_name": props.StringProperty()})
    human_bone = group("TestVrmHumanBone", {"node": props.PointerProperty(type=node)})
    vrm0_bone = group(
        "TestVrm0HumanBone",
        {"bone": props.StringProperty(), "node": props.PointerProperty(type=node)},
    )
    bones1 = group(
        "TestVrm1HumanBones", {n: props.PointerProperty(type=human_bone) for n in vrm1_names}
    )
    humanoid1 = group("TestVrm1Humanoid", {"human_bones": props.PointerProperty(type=bones1)})
    humanoid0 = group("TestVrm0Humanoid", {"human_bones": props.CollectionProperty(type=vrm0_bone)})
    vrm1 = group("TestVrm1", {"humanoid": props.PointerProperty(type=humanoid1)})
    vrm0 = group("TestVrm0", {"humanoid": props.PointerProperty(type=humanoid0)})
    extension = group(
        "TestVrmExtension",
        {
            "spec_version": props.StringProperty(default="1.0"),
            "vrm0": props.PointerProperty(type=vrm0),
            "vrm1": props.PointerProperty(type=vrm1),
        },
    )
    bpy.types.Armature.vrm_addon_extension = props.PointerProperty(type=extension)
    return classes


@pytest.mark.parametrize("version", [0, 1])
def test_the_vrm_addons_humanoid_names_the_bones(bpy, empty_scene, ext_module, version):
    vh = ext_module("addon.core.vrm_humanoid")
    roles = vh.humanoid_roles(version)
    snake = {n: "".join(f"_{c.lower()}" if c.isupper() else c for c in n) for n in roles}
    snake |= {"chest": "chest", "upperChest": "upper_chest"}
    classes = _register_vrm_layout(bpy, list(snake.values()))
    try:
        rig = humanoid("unnamed", "A")  # bone.000 ...: only the metadata says what is what
        arm = build_armature(bpy, "vrm", rig)
        extension = arm.data.vrm_addon_extension
        extension.spec_version = "0.0" if version == 0 else "1.0"
        by_role = {role: name for name, role in roles.items()} | {"chest": "upperChest"}
        for role, bone in rig.expected.items():
            if role not in by_role or role == "neck":  # VRM 1.0 may leave the neck out
                continue
            if version == 1:
                getattr(
                    extension.vrm1.humanoid.human_bones, snake[by_role[role]]
                ).node.bone_name = bone
            else:
                item = extension.vrm0.humanoid.human_bones.add()
                item.bone, item.node.bone_name = by_role[role], bone
        detection = ext_module("addon.blender.character").detect_armature_bone_map(arm)
        assert detection.bone_map.kind == "vrm-metadata"
        assert detection.found_by["hand.L"] == "metadata"
        assert detection.found_by["neck"] == "hierarchy"
        for role, bone in rig.expected.items():
            assert detection.bone_map.bones[role] == bone, role
    finally:
        del bpy.types.Armature.vrm_addon_extension
        for cls in reversed(classes):
            bpy.utils.unregister_class(cls)


def test_a_vrm_files_humanoid_maps_the_rig_its_importer_made(
    bpy, empty_scene, ext_module, tmp_path
):
    # Blender's glTF importer keeps node extras as bone properties but drops the file's
    # extensions: the VRM humanoid is read from the file itself (lucy bake --bone-map).
    rig = humanoid("unnamed", "T")
    arm = build_armature(bpy, "imported", rig)
    vh = ext_module("addon.core.vrm_humanoid")
    by_role = {role: name for name, role in vh.humanoid_roles(1).items()}
    by_role["chest"] = "upperChest"
    nodes = [{"name": n} for n in rig.names]
    human = {
        by_role[role]: {"node": rig.names.index(bone)}
        for role, bone in rig.expected.items()
        if role in by_role and role != "neck"  # VRM 1.0 may leave the neck out
    }
    model = tmp_path / "model.gltf"
    model.write_text(
        json.dumps(
            {"nodes": nodes, "extensions": {"VRMC_vrm": {"humanoid": {"humanBones": human}}}}
        )
    )
    given = vh.load_bone_map(model)
    assert "neck" not in given.bones
    resolved = ext_module("addon.blender.character").bone_map_for(arm, given)
    assert resolved.kind == "vrm-metadata" and not resolved.missing_required()
    for role, bone in rig.expected.items():
        assert resolved.bones[role] == bone, role


def _foot_boxes(bpy, arm, rig, bottom: float, forward: float = -1.0):
    """A box round each foot from heel to toe tip, its underside at ``bottom`` (m),
    skinned to ``arm`` by an Armature modifier (as a character's shoes are)."""
    import bmesh

    mesh = bpy.data.meshes.new("shoes")
    shape = bmesh.new()
    for side in "LR":
        ankle = rig.heads[rig.names.index(rig.expected[f"foot.{side}"])]
        heel, toe = ankle[1] - forward * 0.06, ankle[1] + forward * 0.19
        centre = (ankle[0], 0.5 * (heel + toe), bottom + 0.04)
        made = bmesh.ops.create_cube(shape, size=1.0)
        bmesh.ops.scale(shape, vec=(0.09, abs(toe - heel), 0.08), verts=made["verts"])
        bmesh.ops.translate(shape, vec=centre, verts=made["verts"])
    shape.to_mesh(mesh)
    shape.free()
    obj = bpy.data.objects.new("shoes", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.modifiers.new("Armature", "ARMATURE").object = arm
    return obj


def test_the_floor_is_the_meshs_lowest_point_below_the_ankles(bpy, empty_scene, ext_module):
    rig = humanoid("unnamed", "A")
    up = np.array([0.0, 0.0, 0.4])
    lifted = dataclasses.replace(rig, heads=rig.heads + up, tails=rig.tails + up)
    arm = build_armature(bpy, "lifted", lifted)
    adapter = ext_module("addon.blender.character")
    bones_only = adapter.character_from_armature(arm)
    toes = [lifted.names.index(lifted.expected[f"toe.{s}"]) for s in "LR"]
    lowest_bone = float(lifted.tails[toes, 2].min())  # the toe tips
    assert bones_only.frame.offset[2] == pytest.approx(-lowest_bone)
    _foot_boxes(bpy, arm, lifted, bottom=lowest_bone - 0.012)
    on_shoes = adapter.character_from_armature(arm)
    assert on_shoes.frame.offset[2] == pytest.approx(-(lowest_bone - 0.012), abs=1e-6)


def test_with_no_toe_bones_the_meshs_feet_give_the_facing(bpy, empty_scene, ext_module):
    rig = _turned(humanoid("unnamed", "T"), math.pi)  # faces +Y, as a VRM 0.x does
    arm = build_armature(bpy, "toeless", rig)
    toes = [rig.expected[f"toe.{s}"] for s in "LR"]
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    for name in toes:
        arm.data.edit_bones.remove(arm.data.edit_bones[name])
    bpy.ops.object.mode_set(mode="OBJECT")
    adapter = ext_module("addon.blender.character")
    # bones alone cannot tell: nothing names a side, no joint is forward of the ankles
    assert adapter.detect_armature_bone_map(arm).facing.evidence == "default"
    _foot_boxes(bpy, arm, rig, bottom=0.0, forward=+1.0)
    detection = adapter.detect_armature_bone_map(arm)
    assert detection.facing.evidence == "mesh" and detection.yaw == pytest.approx(math.pi)
    for role in ("thigh.L", "hand.L", "foot.R", "upper_arm.R"):
        assert detection.bone_map.bones[role] == rig.expected[role], role
    character = adapter.character_from_armature(arm)
    assert character.head("thigh.L")[0] > 0


def test_a_made_up_toe_tail_leaves_the_toe_tip_to_the_shoes(bpy, empty_scene, ext_module):
    """A glTF import (Godette, VRM 0.x) stands its toe bones' tails straight up: the bones
    then put the toe tip 45% of the ball's run beyond the ball, short of where the shoe
    ends, and a foot pitched toes-down in a stride pushes the shoe's end through the
    floor (4.5 cm on Godette). The skinned mesh shows where the shoe ends: that is the
    toe tip the sole is kept above the floor with."""
    rig = _turned(humanoid("unnamed", "T"), math.pi)  # faces +Y, as a VRM 0.x does
    tails = rig.tails.copy()
    for side in "LR":
        toe = rig.names.index(rig.expected[f"toe.{side}"])
        tails[toe] = rig.heads[toe] + (0.0, 0.0, 0.085)  # the importer's tail, straight up
    rig = dataclasses.replace(rig, tails=tails)
    arm = build_armature(bpy, "gltf_toes", rig)
    adapter = ext_module("addon.blender.character")
    bones_only = adapter.character_from_armature(arm)
    _foot_boxes(bpy, arm, rig, bottom=0.0, forward=+1.0)  # shoes end 19 cm ahead
    character = adapter.character_from_armature(arm)
    for side in "LR":
        ankle = rig.heads[rig.names.index(rig.expected[f"foot.{side}"])]
        ball = rig.heads[rig.names.index(rig.expected[f"toe.{side}"])]
        # Character frame: facing -Y, so the toe tip's run ahead is -Y.
        short = -bones_only.foot_points(side)[2, 1]
        assert short == pytest.approx(1.45 * (ball[1] - ankle[1]), abs=1e-6)
        assert -character.foot_points(side)[2, 1] == pytest.approx(0.19, abs=1e-3)
        assert character.foot_points(side)[2, 0] == pytest.approx(0.0, abs=0.01)


def test_a_bridge_stream_drives_a_vrm_like_rig_live_knees_forward_sides_right(
    bpy, empty_scene, ext_module, tmp_path
):
    """A VRM 0.x as Blender's glTF importer makes it: facing +Y, every bone's tail made
    up straight up. The real bridge's stream of a performer walking in place drives it
    through the live session: its left stays its left (at -X, facing +Y) and its knees
    bend forward (+Y), the way the performer's do."""
    import time

    rig = _turned(humanoid("vrm", "T"), math.pi)
    rig = dataclasses.replace(
        rig,
        tails=rig.heads + np.array([0.0, 0.0, 0.1]),  # the importer's tails: all up
        z_hints=np.tile([0.0, 1.0, 0.0], (len(rig.names), 1)),
    )
    arm = build_armature(bpy, "vrm_like", rig)
    live = ext_module("addon.blender.live_session")
    session = live.LiveSession(arm.name, port=0).start()
    # Streams until 30 poses are applied and the knees have bent: on a loaded machine the
    # performer's profile (the bridge's status, every 0.5 s) and the rig's first solve
    # took up most of a 3 s stream (10 applied poses needed; 4 seen).
    process = run_one_performer_bridge(
        tmp_path, session.receiver.port, "sim://walk_in_place?height=1.70&seed=1", UNTIL_ENDED_S
    )

    def head(role: str) -> np.ndarray:
        return np.array(arm.matrix_world @ arm.pose.bones[rig.expected[role]].head)

    sides, knees, bends = [], [], []

    def tick():
        session.tick(empty_scene)
        bpy.context.view_layer.update()
        if session.status.applied:
            left, right = head("thigh.L"), head("thigh.R")
            sides.append(left[0] < right[0])
            for side in "LR":
                hip, knee, ankle = (head(f"{r}.{side}") for r in ("thigh", "shin", "foot"))
                axis = (ankle - hip) / np.linalg.norm(ankle - hip)
                bend = (knee - hip) - np.dot(knee - hip, axis) * axis
                knees.append(bend[1] > -0.01 * 1.7)
                bends.append(float(np.linalg.norm(bend)))
        time.sleep(1 / 60)

    try:
        stream_until(
            process,
            tick,
            lambda: session.status.applied >= 30 and max(bends, default=0.0) > 0.05,
            "30 poses applied and a knee bent 5 cm off the hip-ankle line",
        )
    finally:
        session.stop()
    assert session.status.last_error == ""
    assert session.status.applied >= 30, session.status
    assert all(sides), f"left and right swapped in {sides.count(False)} of {len(sides)} ticks"
    assert max(bends) > 0.05, f"the knees never bent ({max(bends):.3f} m off the line)"
    assert np.mean(knees) > 0.95, f"knees forward in {np.mean(knees):.0%} of ticks"
