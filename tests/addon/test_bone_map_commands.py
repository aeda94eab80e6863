"""The bone map in the Lucy tab and on the command line, on Rigify's metarig.

Detect, edit, save and load a preset through the operators; place landmark empties and
move one; bake a non-Lucy rig with ``lucy bake --target fk --bone-map FILE.json``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ..conftest import run_lucy

pytestmark = pytest.mark.blender


@pytest.fixture
def metarig(bpy, empty_scene):
    bpy.ops.preferences.addon_enable(module="rigify")
    bpy.ops.object.armature_human_metarig_add()
    arm = bpy.context.object
    yield arm
    bpy.ops.preferences.addon_disable(module="rigify")


def test_detect_edit_save_and_load_through_the_operators(bpy, metarig, ext_module, tmp_path):
    adapter = ext_module("addon.blender.character")
    settings = metarig.data.lucy
    assert len(settings.bone_map) == 0 and adapter.stored_bone_map(metarig) is None
    assert bpy.ops.lucy.detect_bone_map() == {"FINISHED"}
    rows = {item.role: item.bone for item in settings.bone_map}
    assert settings.bone_map_kind == "rigify_metarig"
    assert rows["hips"] == "spine" and rows["head"] == "spine.006"
    # every role is listed, the unmapped ones empty
    roles = ext_module("addon.core.bone_map").ROLES
    assert [item.role for item in settings.bone_map] == list(roles)
    # an edit in the list is what the next character uses
    next(item for item in settings.bone_map if item.role == "chest").bone = "spine.002"
    character = adapter.character_from_armature(metarig)
    assert character.bone_names[character.roles["chest"]] == "spine.002"

    preset = tmp_path / "metarig.json"
    assert bpy.ops.lucy.save_bone_map(filepath=str(preset)) == {"FINISHED"}
    saved = json.loads(preset.read_text())
    assert saved["bones"]["chest"] == "spine.002" and saved["kind"] == "custom"

    assert bpy.ops.lucy.detect_bone_map() == {"FINISHED"}  # back to the detected map
    assert adapter.stored_bone_map(metarig).bones["chest"] == "spine.003"
    assert bpy.ops.lucy.load_bone_map(filepath=str(preset)) == {"FINISHED"}
    assert adapter.stored_bone_map(metarig).bones["chest"] == "spine.002"


def test_a_preset_for_another_rig_is_refused_by_name(bpy, metarig, tmp_path):
    preset = tmp_path / "mixamo.json"
    preset.write_text(
        json.dumps(
            {
                "format": "lucy-bone-map",
                "version": 1,
                "kind": "mixamo",
                "bones": {"hips": "mixamorig:Hips"},
            }
        )
    )
    with pytest.raises(RuntimeError, match=r"no bone for 1 role\(s\) .*hips -> 'mixamorig:Hips'"):
        bpy.ops.lucy.load_bone_map(filepath=str(preset))
    assert len(metarig.data.lucy.bone_map) == 0  # nothing half-loaded


def test_landmark_empties_are_placed_and_the_animator_can_move_them(bpy, metarig, ext_module):
    adapter = ext_module("addon.blender.character")
    automatic = adapter.character_from_armature(metarig)  # placed in memory, no empties
    assert bpy.ops.lucy.place_landmarks() == {"FINISHED"}
    empties = {o.name: o for o in metarig.children if o.name.startswith("LM-")}
    assert set(empties) == set(ext_module("addon.core.landmarks").LANDMARK_NAMES)
    assert empties["LM-palm.L"].parent_bone == "hand.L"
    from_empties = adapter.character_from_armature(metarig)
    for name in automatic.landmark_names:
        np.testing.assert_allclose(
            from_empties.landmark(name), automatic.landmark(name), atol=1e-5, err_msg=name
        )
    # the animator moves the chin forward: the character follows
    chin = empties["LM-chin"]
    chin.location.y -= 0.03
    moved = adapter.character_from_armature(metarig)
    assert moved.landmark("LM-chin")[1] == pytest.approx(automatic.landmark("LM-chin")[1] - 0.03)
    # placing again keeps the moved one; replace puts it back
    assert bpy.ops.lucy.place_landmarks() == {"FINISHED"}
    assert adapter.character_from_armature(metarig).landmark("LM-chin")[1] == pytest.approx(
        moved.landmark("LM-chin")[1]
    )
    assert bpy.ops.lucy.place_landmarks(replace=True) == {"FINISHED"}
    np.testing.assert_allclose(
        adapter.character_from_armature(metarig).landmark("LM-chin"),
        automatic.landmark("LM-chin"),
        atol=1e-5,
    )


def test_a_rig_without_ik_controls_says_to_bake_fk(bpy, metarig, ext_module, tmp_path):
    # Target ik asked for outright (the default is auto now, which bakes such a rig FK).
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target="ik")
    with pytest.raises(bake.BakeError, match=r"has no hand_ik\.L.*bake with target 'fk'"):
        bake.bake_take(tmp_path / "x.take", metarig, bpy.context.scene, options)


def test_lucy_bake_fk_onto_a_metarig_with_a_preset(bpy, metarig, ext_module, tmp_path):
    rig_file = tmp_path / "metarig.blend"
    preset = tmp_path / "metarig.json"
    ext_module("addon.commands").save_bone_map(metarig, preset)
    bpy.ops.wm.save_as_mainfile(filepath=str(rig_file), compress=False)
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
            "2",
            "--quiet-network",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert recorded.returncode == 0, recorded.stderr
    out = tmp_path / "baked.blend"
    result = run_lucy(
        "bake", str(take), "--rig", str(rig_file), "--target", "fk", "--bone-map", str(preset)
    )
    assert result.returncode == 2 and "--out" in result.stderr  # --out is required
    result = run_lucy(
        "bake",
        str(take),
        "--rig",
        str(rig_file),
        "--target",
        "fk",
        "--bone-map",
        str(preset),
        "--out",
        str(out),
        "--fps",  # a timecoded take would otherwise set the scene to its timecode rate
        "24",
    )
    assert result.returncode == 0, result.stderr + result.stdout
    # 2 s at 24 fps (not the timecode's 30: keys from frame 1), both ends; the metarig's
    # A-pose arms turned to hang
    assert "baked 49 frames at 24 fps" in result.stdout
    assert "arms turned from the rest pose" in result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    arm = bpy.data.objects["metarig"]
    stored = json.loads(arm.animation_data.action["lucy_bake"])
    assert stored["target"] == "fk" and stored["bone_map"]["hips"] == "spine"


def test_lucy_bake_names_the_bad_field_of_a_preset(tmp_path):
    preset = tmp_path / "bad.json"
    preset.write_text(json.dumps({"format": "lucy-bone-map", "version": 1, "bones": {"hip": "x"}}))
    (tmp_path / "t.take").write_bytes(b"")  # the preset is read before the take
    result = run_lucy(
        "bake",
        str(tmp_path / "t.take"),
        "--out",
        str(tmp_path / "o.blend"),
        "--bone-map",
        str(preset),
    )
    assert result.returncode == 2
    assert "field 'bones.hip': unknown role" in result.stderr
