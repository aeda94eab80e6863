"""Bone-map detection from names and hierarchy, and bone-map presets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core.character import REQUIRED_ROLES, Character
from lucy_live.addon.core.character_frame import CharacterFrame
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...humanoids import humanoid


def _lucy_skeleton():
    names = [b.name for b in LUCY_LAYOUT.bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent] if b.parent else -1 for b in LUCY_LAYOUT.bones]
    heads = np.array([b.head for b in LUCY_LAYOUT.bones])
    tails = np.array([b.tail for b in LUCY_LAYOUT.bones])
    return names, parents, heads, tails


def test_lucy_maps_to_herself_by_name_and_by_hierarchy():
    names, parents, heads, tails = _lucy_skeleton()
    detection = bm.detect_bone_map(names, parents, heads, tails)
    assert detection.bone_map.kind == "lucy" and detection.complete
    assert all(detection.bone_map.bones[r] == r for r in bm.ROLES)
    assert detection.unmapped == ()
    # The walk alone (names ignored) finds the same body, controls and all.
    walked = bm.map_by_hierarchy(parents, heads, tails)
    assert {r: names[b] for r, b in walked.items()} == {r: r for r in walked}
    assert set(REQUIRED_ROLES) <= set(walked)


@pytest.mark.parametrize("pose", ["T", "A"])
@pytest.mark.parametrize("kind", ["mixamo", "unreal", "vrm", "unnamed"])
def test_other_rigs_are_detected(kind, pose):
    rig = humanoid(kind, pose, fbx=kind == "mixamo")
    detection = bm.detect_bone_map(
        rig.names, rig.parents, rig.world(rig.heads), rig.world(rig.tails)
    )
    assert detection.bone_map.kind == ("hierarchy" if kind == "unnamed" else kind)
    assert detection.complete, detection.describe()
    for role, bone in rig.expected.items():
        assert detection.bone_map.bones.get(role) == bone, role
    if kind == "unnamed":
        assert all(detection.found_by[r] == "hierarchy" for r in REQUIRED_ROLES)
        # fingers have no names to go by: listed as unmapped
        assert "f_index.01.L" in detection.unmapped
        assert "hierarchy" in detection.describe()


def test_names_with_namespaces_and_case_are_matched():
    names = ["Armature|MIXAMORIG1:Hips", "mixamorig1:LeftUpLeg"]
    found = bm.map_by_names(names, bm.mixamo.NAMES)
    assert found == {"hips": names[0], "thigh.L": names[1]}


def test_the_best_kind_wins_over_shared_names():
    # Rigify's metarig shares hand.L etc. with Lucy but calls its pelvis "spine".
    metarig = ["spine", "spine.001", "spine.002", "spine.003", "spine.004", "spine.006"]
    sides = ["shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe"]
    metarig += [f"{n}.{s}" for n in sides for s in "LR"]
    chain = list(range(-1, len(metarig) - 1))
    zeros = np.zeros((len(metarig), 3))
    detection = bm.detect_bone_map(metarig, chain, zeros, zeros + 1)
    assert detection.bone_map.kind == "rigify_metarig"
    assert detection.bone_map.bones["hips"] == "spine"
    assert detection.bone_map.bones["head"] == "spine.006"
    assert detection.scores["rigify_metarig"] > detection.scores["lucy"]
    deform = [f"DEF-{n}" for n in metarig]
    assert bm.detect_bone_map(deform, chain, zeros, zeros + 1).bone_map.kind == "rigify_deform"


def test_cmu_bvh_conversions_are_told_apart():
    mb = ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Head", "LeftShoulder", "LeftArm"]
    mb += ["LThumb"]  # only the CMU conversion has it: Mixamo names the rest the same
    mx = ["Hips", "lowerback", "Chest", "Chest2", "lowerneck", "Head", "LeftCollar"]
    mx += ["LeftShoulder", "LeftElbow"]
    for names, kind, upper in ((mb, "bvh_cmu", "LeftArm"), (mx, "bvh_cmu_max", "LeftShoulder")):
        zeros = np.zeros((len(names), 3))
        found = bm.detect_bone_map(names, list(range(-1, len(names) - 1)), zeros, zeros)
        assert found.bone_map.kind == kind
        assert found.bone_map.bones["upper_arm.L"] == upper


def test_a_detected_map_builds_a_character_in_any_rest_pose():
    rig = humanoid("vrm", "A")
    detection = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails)
    bones = [
        (n, tuple(h), tuple(t), rig.names[p] if p >= 0 else None, tuple(z))
        for n, h, t, p, z in zip(
            rig.names, rig.heads, rig.tails, rig.parents, rig.z_hints, strict=True
        )
    ]
    lms = [
        ("LM-palm.L", "J_Bip_L_Hand", (0.7, 0, 1.2)),
        ("LM-palm.R", "J_Bip_R_Hand", (-0.7, 0, 1.2)),
        ("LM-sole.L", "J_Bip_L_Foot", (0.09, 0, 0)),
        ("LM-sole.R", "J_Bip_R_Foot", (-0.09, 0, 0)),
    ]
    character = Character.from_bones(bones, lms, bone_map=dict(detection.bone_map.bones))
    assert character.upper_arm("L") == pytest.approx(0.29)
    assert character.bone_names[character.roles["chest"]] == "J_Bip_C_UpperChest"
    assert character.frame.is_identity


# --------------------------------------------------------------------------------------
def test_preset_round_trip(tmp_path):
    rig = humanoid("unreal")
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    path = found.save(tmp_path / "unreal.json")
    loaded = bm.BoneMap.load(path)
    assert loaded == found and loaded.kind == "unreal"
    data = json.loads(path.read_text())
    assert data["format"] == "lucy-bone-map" and next(iter(data["bones"])) == "hips"
    edited = loaded.with_bone("jaw", "spine_02").with_bone("toe.L", None)
    assert edited.bones["jaw"] == "spine_02" and "toe.L" not in edited.bones
    assert edited.kind == "custom" and "toe.L" in edited.unmapped()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "other"}, r"field 'format': expected 'lucy-bone-map'"),
        ({"version": 9}, r"field 'version': expected 1"),
        ({"bones": []}, r"field 'bones': expected an object"),
        ({"bones": {"hnad.L": "hand_l"}}, r"field 'bones.hnad.L': unknown role"),
        ({"bones": {"hand.L": 3}}, r"field 'bones.hand.L': expected a bone name, got 3"),
        (
            {"bones": {"hand.L": "hand", "hand.R": "hand"}},
            r"field 'bones.hand.R': bone 'hand' already plays role 'hand.L'",
        ),
        ({"kind": 4}, r"field 'kind': expected a string"),
    ],
)
def test_bad_presets_name_the_field(tmp_path, change, message):
    data = {"format": "lucy-bone-map", "version": 1, "kind": "x", "bones": {"hips": "pelvis"}}
    data.update(change)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(bm.BoneMapError, match=message) as error:
        bm.BoneMap.load(path)
    assert str(path) in str(error.value)


def test_not_json_is_reported(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{")
    with pytest.raises(bm.BoneMapError, match="not JSON"):
        bm.BoneMap.load(path)


# --------------------------------------------------------------------------------------
def test_character_frame_of_an_fbx_import_is_metres_z_up():
    rig = humanoid("mixamo", fbx=True)
    frame = CharacterFrame.from_matrix(rig.object_matrix)
    assert frame.scale == pytest.approx(0.01)
    np.testing.assert_allclose(
        frame.points_to_character(rig.heads), rig.world(rig.heads), atol=1e-12
    )
    back = frame.points_to_armature(frame.points_to_character(rig.heads))
    np.testing.assert_allclose(back, rig.heads, atol=1e-9)
    # a turn about world Z is the same turn about the armature's (local Y) axis
    from lucy_live.common import rotation_arrays as quat

    turn = quat.from_axis_angle(np.array([0.0, 0, 1]), 0.7)
    local = frame.deltas_to_armature(turn)
    np.testing.assert_allclose(quat.rotate(local, [0, 1.0, 0]), [0, 1.0, 0], atol=1e-9)
    np.testing.assert_allclose(quat.to_rotation_vector(local), [0, 0.7, 0], atol=1e-9)
    standing = frame.standing_on_floor(-0.9)
    np.testing.assert_allclose(standing.offset, [0, 0, 0.9])
    assert frame.standing_on_floor(0.02) is frame


def test_character_frame_refuses_non_uniform_scale():
    with pytest.raises(ValueError, match="expected a uniform scale"):
        CharacterFrame.from_matrix(np.diag([1.0, 2.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="mirrored"):
        CharacterFrame.from_matrix(np.diag([-1.0, 1.0, 1.0, 1.0]))


# --------------------------------------------------------------------------------------
def _scaled_with_collar_out(kind: str, pose: str, collar_out: float, height: float = 1.5):
    """``humanoid(kind, pose)`` scaled to ``height`` m (head-top tail), its collars
    starting ``collar_out`` x height from the midline and its arms moved out as far, so
    each collar is as long as an arm bone (as on a VRM: collar 0.079 m off the midline)."""
    rig = humanoid(kind, pose)
    scale = height / float(rig.tails[:, 2].max())
    heads, tails = rig.heads * scale, rig.tails * scale
    collars = [rig.names.index(rig.expected[f"shoulder.{s}"]) for s in "LR"]
    for b in collars:
        sign = np.sign(heads[b, 0])
        shift = sign * (collar_out * height - abs(heads[b, 0]))
        heads[b, 0] += shift
        arm = [c for c in range(len(rig.names)) if b in _ancestors(rig.parents, c)]
        heads[arm, 0] += sign * 0.06
        tails[arm, 0] += sign * 0.06
        tails[b, 0] += sign * 0.06
    return rig, heads, tails


def _ancestors(parents, b):
    out = []
    while parents[b] >= 0:
        b = parents[b]
        out.append(b)
    return out


@pytest.mark.parametrize("pose", ["T", "A"])
@pytest.mark.parametrize("collar_out", [0.02, 0.0527, 0.065, 0.075])
def test_a_collar_past_the_middle_is_still_the_shoulder(pose, collar_out):
    rig, heads, tails = _scaled_with_collar_out("unnamed", pose, collar_out)
    collar_length = np.linalg.norm(tails - heads, axis=1)[
        rig.names.index(rig.expected["shoulder.L"])
    ]
    assert collar_length > bm.LONG_ARM_BONE * 1.5  # as long as an arm bone: the trap
    walked = bm.map_by_hierarchy(rig.parents, heads, tails)
    for role in ("shoulder", "upper_arm", "forearm", "hand"):
        for side in "LR":
            assert rig.names[walked[f"{role}.{side}"]] == rig.expected[f"{role}.{side}"], (
                f"{role}.{side}"
            )


def _with_made_up_tails(rig):
    """``rig``'s rest tails as Blender's glTF importer can leave them: the head's end
    21 m up, the legs' 41 m below the floor (along each bone's own axis)."""
    heads, tails = rig.world(rig.heads), rig.world(rig.tails).copy()
    for b, name in enumerate(rig.names):
        axis = (tails[b] - heads[b]) / np.linalg.norm(tails[b] - heads[b])
        if b == int(np.argmax(tails[:, 2])):
            tails[b] = heads[b] + axis * (21.0 - heads[b, 2]) / axis[2]
        elif name in {rig.expected[f"{r}.{s}"] for r in ("thigh", "shin") for s in "LR"}:
            tails[b] = heads[b] + axis * (heads[b, 2] + 41.0) / -axis[2]
    return heads, tails


@pytest.mark.parametrize("kind", ["unnamed", "vrm"])
@pytest.mark.parametrize("pose", ["T", "A"])
def test_tails_an_importer_made_up_are_not_anatomy(kind, pose):
    rig = humanoid(kind, pose)
    heads, tails = _with_made_up_tails(rig)
    assert tails[:, 2].max() == pytest.approx(21.0) and tails[:, 2].min() < -40
    detection = bm.detect_bone_map(rig.names, rig.parents, heads, tails)
    assert detection.complete, detection.describe()
    for role, bone in rig.expected.items():
        assert detection.bone_map.bones.get(role) == bone, role
    fixed = bm.plausible_tails(rig.parents, heads, tails)
    assert fixed[:, 2].max() < 1.9 and fixed[:, 2].min() > -0.1
    thigh = rig.names.index(rig.expected["thigh.L"])
    knee = heads[rig.names.index(rig.expected["shin.L"])]
    np.testing.assert_allclose(fixed[thigh], knee, atol=1e-9)  # along the bone, to the knee
    kept = np.linalg.norm(tails - heads, axis=1) < 0.5
    np.testing.assert_array_equal(fixed[kept], tails[kept])  # plausible tails stay


@pytest.mark.parametrize(
    ("thumbs", "version"),
    [
        (("Metacarpal", "Proximal", "Distal"), "1.0"),
        (("Proximal", "Intermediate", "Distal"), "0.x"),
    ],
)
def test_vrm_humanoid_names_of_either_version_map_the_thumb(thumbs, version):
    names = [f"left{n}" for n in ("UpperArm", "LowerArm", "Hand")]
    names += [f"leftThumb{joint}" for joint in thumbs]
    found = bm.map_by_names(names, bm.vrm.NAMES)
    assert [found[f"thumb.0{i}.L"] for i in (1, 2, 3)] == names[3:], version
