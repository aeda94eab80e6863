"""A VRM model's own humanoid metadata (VRM 0.x and 1.0) as a bone map, from glTF JSON
and from .vrm/.glb files written here byte for byte."""

from __future__ import annotations

import json
import os
import struct

import pytest

from lucy_live.addon.core import vrm_humanoid as vh
from lucy_live.addon.core.character import REQUIRED_ROLES

# VRoid Studio's bone names (J_Bip_), as a VRoid export's glTF nodes carry them; the VRM
# humanoid names are the specification's (VRM 0.x humanBones list).
_VROID = {
    "hips": "J_Bip_C_Hips",
    "spine": "J_Bip_C_Spine",
    "chest": "J_Bip_C_Chest",
    "upperChest": "J_Bip_C_UpperChest",
    "neck": "J_Bip_C_Neck",
    "head": "J_Bip_C_Head",
    "leftEye": "J_Adj_L_FaceEye",
    **{
        f"{word}{limb}": f"J_Bip_{side}_{bone}"
        for side, word in (("L", "left"), ("R", "right"))
        for limb, bone in (
            ("Shoulder", "Shoulder"),
            ("UpperArm", "UpperArm"),
            ("LowerArm", "LowerArm"),
            ("Hand", "Hand"),
            ("UpperLeg", "UpperLeg"),
            ("LowerLeg", "LowerLeg"),
            ("Foot", "Foot"),
            ("Toes", "ToeBase"),
            ("ThumbProximal", "Thumb1"),
            ("ThumbIntermediate", "Thumb2"),
            ("ThumbDistal", "Thumb3"),
            ("IndexProximal", "Index1"),
        )
    },
}


def _vrm0() -> dict:
    nodes = [{"name": "Root"}] + [{"name": bone} for bone in _VROID.values()]
    human = [{"bone": vrm, "node": i + 1, "useDefaultValues": True} for i, vrm in enumerate(_VROID)]
    return {
        "asset": {"version": "2.0"},
        "nodes": nodes,
        "extensions": {"VRM": {"humanoid": {"humanBones": human}}},
    }


def _vrm1() -> dict:
    # VRM 1.0 counts the thumb Metacarpal, Proximal, Distal (0.x: Proximal, Intermediate, Distal)
    renamed = {
        "leftThumbProximal": "leftThumbMetacarpal",
        "leftThumbIntermediate": "leftThumbProximal",
        "rightThumbProximal": "rightThumbMetacarpal",
        "rightThumbIntermediate": "rightThumbProximal",
    }
    names = [renamed.get(vrm, vrm) for vrm in _VROID]
    nodes = [{"name": bone} for bone in _VROID.values()]
    human = {name: {"node": i} for i, name in enumerate(names)}
    return {
        "nodes": nodes,
        "extensions": {"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": human}}},
    }


@pytest.mark.parametrize("make", [_vrm0, _vrm1])
def test_both_versions_name_the_same_roles(make):
    found = vh.bone_map_from_gltf(make())
    assert found.kind == "vrm-metadata"
    assert not found.missing_required()
    assert found.bones["chest"] == "J_Bip_C_UpperChest"  # the arms hang from the upper chest
    assert found.bones["thigh.R"] == "J_Bip_R_UpperLeg"
    assert found.bones["toe.L"] == "J_Bip_L_ToeBase"
    assert found.bones["shoulder.L"] == "J_Bip_L_Shoulder"
    assert [found.bones[f"thumb.0{i}.L"] for i in (1, 2, 3)] == [
        "J_Bip_L_Thumb1",
        "J_Bip_L_Thumb2",
        "J_Bip_L_Thumb3",
    ]
    assert "J_Adj_L_FaceEye" not in found.bones.values()  # eyes have no role
    assert set(REQUIRED_ROLES) <= set(found.bones)


def test_a_chest_without_an_upper_chest_is_the_chest():
    gltf = _vrm0()
    human = gltf["extensions"]["VRM"]["humanoid"]["humanBones"]
    human[:] = [b for b in human if b["bone"] != "upperChest"]
    assert vh.bone_map_from_gltf(gltf).bones["chest"] == "J_Bip_C_Chest"


def _glb(gltf: dict, binary: bytes = b"\0" * 8) -> bytes:
    text = json.dumps(gltf).encode()
    text += b" " * (-len(text) % 4)
    length = 12 + 8 + len(text) + 8 + len(binary)
    return (
        struct.pack("<4sII", b"glTF", 2, length)
        + struct.pack("<I4s", len(text), b"JSON")
        + text
        + struct.pack("<I4s", len(binary), b"BIN\0")
        + binary
    )


def test_a_vrm_file_is_read_from_its_json_chunk(tmp_path):
    path = tmp_path / "model.vrm"
    path.write_bytes(_glb(_vrm1(), binary=b"\xff" * 4096))
    assert vh.bone_map_from_file(path) == vh.bone_map_from_gltf(_vrm1())
    text = tmp_path / "model.gltf"
    text.write_text(json.dumps(_vrm0()))
    assert vh.bone_map_from_file(text).bones["hips"] == "J_Bip_C_Hips"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda g: g.pop("extensions"), r"no VRM humanoid .*extensions.VRMC_vrm.*not a VRM model"),
        (
            lambda g: g["extensions"]["VRM"].pop("humanoid"),
            r"field 'extensions.VRM.humanoid.humanBones' is missing",
        ),
        (
            lambda g: g["extensions"]["VRM"]["humanoid"]["humanBones"][2].update(node=99),
            r"field 'extensions.VRM.humanoid.humanBones\[2\].node': expected a node index .*got 99",
        ),
        (
            lambda g: g["extensions"]["VRM"]["humanoid"]["humanBones"][0].update(bone=7),
            r"field 'extensions.VRM.humanoid.humanBones\[0\].bone': expected a humanoid bone name",
        ),
        (lambda g: g["nodes"][1].pop("name"), r"field 'nodes\[1\].name' \(humanoid bone 'hips'\)"),
        (lambda g: g.update(nodes={}), r"field 'nodes': expected a list"),
    ],
)
def test_bad_metadata_names_the_field(tmp_path, change, message):
    gltf = _vrm0()
    change(gltf)
    path = tmp_path / "bad.vrm"
    path.write_bytes(_glb(gltf))
    with pytest.raises(vh.VrmMetadataError, match=message) as error:
        vh.bone_map_from_file(path)
    assert str(path) in str(error.value)


def test_a_vrm1_humanoid_that_is_not_an_object_is_refused():
    gltf = _vrm1()
    gltf["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"] = []
    with pytest.raises(
        vh.VrmMetadataError, match=r"'extensions.VRMC_vrm.humanoid.humanBones': expected an object"
    ):
        vh.bone_map_from_gltf(gltf, "m.vrm")


def test_duplicate_bones_in_metadata_are_refused():
    gltf = _vrm0()
    gltf["extensions"]["VRM"]["humanoid"]["humanBones"][1]["node"] = 1  # spine -> the hips node
    with pytest.raises(vh.VrmMetadataError, match=r"m.vrm: .*'J_Bip_C_Hips' already plays role"):
        vh.bone_map_from_gltf(gltf, "m.vrm")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"glTF" + struct.pack("<II", 1, 40) + b"\0" * 8, r"binary glTF version 1; expected 2"),
        (b"glTF\x02\0\0\0", r"too short for a binary glTF header"),
        (b"glTF" + struct.pack("<III4s", 2, 1000, 500, b"JSON"), r"truncated"),
        (b"glTF" + struct.pack("<III4s", 2, 28, 8, b"BIN\0") + b"\0" * 8, r"first chunk type"),
        (b"glTF" + struct.pack("<III4s", 2, 28, 8, b"JSON") + b"{{{{{{{{", r"not JSON"),
        (b"\xff\xfe not json", r"not JSON"),
    ],
)
def test_broken_files_are_refused_with_the_reason(tmp_path, data, message):
    path = tmp_path / "broken.glb"
    path.write_bytes(data)
    with pytest.raises(vh.VrmMetadataError, match=message):
        vh.read_gltf_json(path)


def test_only_the_json_chunk_is_read_and_its_size_is_bounded(tmp_path):
    path = tmp_path / "big.glb"
    path.write_bytes(_glb(_vrm0()))
    with pytest.raises(vh.VrmMetadataError, match=r"at most 100 are read"):
        vh.read_gltf_json(path, max_bytes=100)


def test_a_fifo_or_a_missing_file_is_refused(tmp_path):
    fifo = tmp_path / "fifo.vrm"
    os.mkfifo(fifo)
    with pytest.raises(vh.VrmMetadataError, match="not a regular file"):
        vh.read_gltf_json(fifo)
    with pytest.raises(vh.VrmMetadataError, match="cannot read"):
        vh.read_gltf_json(tmp_path / "absent.vrm")


def test_metadata_is_trusted_and_the_rest_detected():
    from lucy_live.addon.core import bone_map as bm

    from ...humanoids import humanoid

    rig = humanoid("unnamed", "A")  # names say nothing: bone.000 ...
    truth = dict(rig.expected)
    # a VRM 1.0 humanoid may leave roles out (the neck, the chest): name three only
    metadata = bm.BoneMap({r: truth[r] for r in ("hips", "upper_arm.L", "hand.L")}, vh.KIND)
    detection = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails, metadata)
    assert detection.bone_map.kind == "vrm-metadata" and detection.complete
    assert detection.found_by["upper_arm.L"] == "metadata"
    assert detection.found_by["neck"] == "hierarchy"
    for role in REQUIRED_ROLES:
        assert detection.bone_map.bones[role] == truth[role], role


def test_a_bone_map_is_loaded_from_a_vrm_or_a_preset(tmp_path):
    model = tmp_path / "model.VRM"
    model.write_bytes(_glb(_vrm0()))
    assert vh.load_bone_map(model).kind == "vrm-metadata"
    preset = vh.load_bone_map(model).save(tmp_path / "preset.json")
    assert vh.load_bone_map(preset) == vh.load_bone_map(model)
    (tmp_path / "other.json").write_text("{}")
    with pytest.raises(vh.BoneMapError, match="field 'format'"):
        vh.load_bone_map(tmp_path / "other.json")
