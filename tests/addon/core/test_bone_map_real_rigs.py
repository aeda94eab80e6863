"""Detection on the skeletons of real third-party rigs as Blender's glTF importer builds
them: bone names, parents and rest heads/tails extracted into JSON (each file names its
source, commit and licence), so these tests need neither the model files nor Blender. The
extracts are of fetched third-party files, so like the files they are never committed:
they are looked for in ``../shared/data/rigs/derived/`` and ``tests/data/rigs/derived/``
(see ``tests/data/rigs/SOURCES.md``), and each test skips, naming the file, without them.

- Godette (VRM 0.x, CC-BY 3.0): faces +Y with an identity object rotation, every tail
  made up pointing straight up, hair bones above the head, bones named
  ``thigh.l_Armature``; its VRM humanoid names all 45 humanoid bones.
- Adventurer (Quaternius, CC0): faces -Y; its legs hang from ``Body``, not ``Hips``, and
  end at ``LowerLeg``; the feet are IK targets hanging from ``Root``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core import facing as fc
from lucy_live.addon.core import vrm_humanoid as vh
from lucy_live.addon.core.character import REQUIRED_ROLES

REPO = Path(__file__).resolve().parents[3]
DERIVED = (
    REPO.parent / "shared" / "data" / "rigs" / "derived",
    REPO / "tests" / "data" / "rigs" / "derived",
)


def _read(name: str) -> dict:
    """The extract ``name`` from the first folder of :data:`DERIVED` that has it."""
    for folder in DERIVED:
        if (folder / name).is_file():
            return json.loads((folder / name).read_text())
    pytest.skip(f"{name}: a real rig's extract, not in {' or '.join(map(str, DERIVED))}")


def _skeleton(name: str):
    data = _read(name)
    assert data["object_matrix_identity"]
    return data["names"], data["parents"], np.array(data["heads"]), np.array(data["tails"])


def _godette_metadata() -> bm.BoneMap:
    return vh.bone_map_from_gltf(_read("godette_vrm0_humanoid.json"))


GODETTE = {
    "hips": "pelvis_Armature",
    "spine": "tummy_Armature",
    "chest": "chest_Armature",
    "neck": "neck_Armature",
    "head": "head_Armature",
    **{
        f"{role}.{side}": f"{bone}.{side.lower()}_Armature"
        for side in "LR"
        for role, bone in (
            ("shoulder", "shoulder"),
            ("upper_arm", "upper_arm"),
            ("forearm", "lowerarm"),
            ("hand", "hand"),
            ("thigh", "thigh"),
            ("shin", "shin"),
            ("foot", "foot"),
            ("toe", "toes"),
        )
    },
}


def test_godettes_metadata_names_every_humanoid_bone():
    metadata = _godette_metadata()
    assert metadata.kind == "vrm-metadata" and len(metadata.bones) == 45
    assert {r: metadata.bones[r] for r in GODETTE} == GODETTE
    assert metadata.bones["f_middle.01.L"] == "f2a.l_Armature"


@pytest.mark.parametrize("with_metadata", [False, True])
def test_godette_faces_plus_y_and_is_mapped_on_the_right_sides(with_metadata):
    names, parents, heads, tails = _skeleton("godette_vrm0_skeleton.json")
    thigh_l = names.index("thigh.l_Armature")
    assert heads[thigh_l, 0] < 0  # its left is at -X: it faces +Y
    metadata = _godette_metadata() if with_metadata else None
    detection = bm.detect_bone_map(names, parents, heads, tails, metadata)
    assert detection.complete, detection.describe()
    assert detection.facing.evidence == "toes"
    assert detection.yaw == pytest.approx(math.pi)
    for role, bone in GODETTE.items():
        assert detection.bone_map.bones[role] == bone, role
    turned = fc.turn(heads, detection.yaw)
    bm.check_sides(detection.bone_map, names, turned)


def test_godettes_made_up_tails_stay_inside_her_mesh():
    # every tail points straight up, 0.1-0.27 m long: the hair's stick out of the top
    names, parents, heads, tails = _skeleton("godette_vrm0_skeleton.json")
    low, high = np.array(_read("godette_vrm0_skeleton.json")["mesh_bounds"])
    hair = names.index("HairBall_Center_End")
    assert tails[hair, 2] > high[2] + 0.1  # the importer's tail: 0.21 m straight up
    fixed = bm.plausible_tails(parents, heads, tails, (low, high))
    assert fixed[:, 2].max() <= high[2] + 0.016  # within 1% of the extent of the top
    assert fixed[hair, 2] == pytest.approx(high[2], abs=0.016)
    np.testing.assert_allclose(fixed[hair, :2], tails[hair, :2], atol=1e-9)  # along the bone
    assert np.all(fixed[:, 2] >= low[2] - 0.016)
    inside = np.all((tails >= low - 0.015) & (tails <= high + 0.015), axis=1)
    np.testing.assert_array_equal(fixed[inside], tails[inside])


def test_the_adventurers_legs_hang_from_its_body():
    names, parents, heads, tails = _skeleton("adventurer_gltf_skeleton.json")
    detection = bm.detect_bone_map(names, parents, heads, tails)
    assert detection.complete, detection.describe()
    assert detection.yaw == 0.0
    bones = detection.bone_map.bones
    expected = {
        "hips": "Body",  # the bone the legs and the spine hang from ("Hips" carries the spine)
        "chest": "Chest",
        "neck": "Neck",
        "head": "Head",
        "shoulder.L": "Shoulder.L",
        "upper_arm.L": "UpperArm.L",
        "forearm.L": "LowerArm.L",
        "hand.L": "Wrist.L",
        "thigh.L": "UpperLeg.L",
        "shin.L": "LowerLeg.L",
        "foot.L": "Foot.L",
        "thigh.R": "UpperLeg.R",
        "hand.R": "Wrist.R",
    }
    assert {r: bones.get(r) for r in expected} == expected
    assert set(REQUIRED_ROLES) <= set(bones)
