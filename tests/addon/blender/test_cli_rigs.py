"""The user's commands on rigs that are not Lucy: a rig saved in Edit Mode is baked and
saved in Object Mode with its action playing; ``lucy live`` and ``lucy render-node`` pick
their armature as ``lucy bake`` does; the Bake Take operator defaults to auto and takes a
bake its bones do not follow back off the rig."""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import numpy as np
import pytest

from ...bridge_record import record_take
from ...conftest import run_lucy
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender

FPS = 30


@pytest.fixture(scope="module")
def step_take(tmp_path_factory):
    take = tmp_path_factory.mktemp("rigs") / "step.take"
    record_take("sim://step?height=1.70&speed=max", take, 3, timeout=180)
    return take


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _hand_at(bpy, arm, frame: int) -> np.ndarray:
    bpy.context.scene.frame_set(frame)
    evaluated = arm.evaluated_get(bpy.context.evaluated_depsgraph_get())
    return np.array(evaluated.pose.bones["mixamorig:LeftHand"].head)


def test_a_rig_saved_in_edit_mode_is_baked_and_saved_in_object_mode(
    bpy, empty_scene, ext_module, step_take, tmp_path
):
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    rig = tmp_path / "edited.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(rig))
    bpy.ops.wm.open_mainfile(filepath=str(rig))
    assert bpy.data.objects["Mixamo"].mode == "EDIT"  # the file keeps the mode it was saved in

    out = tmp_path / "baked.blend"
    result = run_lucy("bake", str(step_take), "--rig", str(rig), "--out", str(out), "--fps", "30")
    assert result.returncode == 0, result.stderr + result.stdout
    assert "Mixamo: was in Edit Mode; switched to Object Mode for the bake" in result.stdout
    assert "rig 'Mixamo': kind mixamo" in result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    arm = bpy.data.objects["Mixamo"]
    assert arm.mode == "OBJECT"
    assert bpy.context.mode == "OBJECT"
    action = arm.animation_data.action
    assert json.loads(action["lucy_bake"])["target"] == "fk"  # auto, no IK controls
    scene = bpy.context.scene
    first, last = scene.frame_start, scene.frame_end
    assert last - first == 3 * FPS
    # the action plays: the hand moves between frames as the performer steps and claps
    heads = [_hand_at(bpy, arm, f) for f in range(first, last + 1, 10)]
    assert max(np.linalg.norm(h - heads[0]) for h in heads) > 0.02


def test_live_and_render_node_pick_their_armature_as_the_bake_does(bpy, empty_scene, tmp_path):
    build_armature(bpy, "Anna", humanoid("mixamo", "T"))
    build_armature(bpy, "Ben", humanoid("unreal", "A"))
    two = tmp_path / "two.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(two))
    for command in ("live", "render-node"):
        base = [command, "--source", "udp://127.0.0.1:9", "--seconds", "0.2", "--rig", str(two)]
        result = run_lucy(*base)
        assert result.returncode == 2, result.stderr + result.stdout
        (error,) = result.stderr.strip().splitlines()
        assert "the scene has 2 armatures ('Anna', 'Ben'): name the one to drive with " in error
        result = run_lucy(*base, "--armature", "Cleo")
        assert result.returncode == 2
        assert "no armature named 'Cleo' (--armature); it has 'Anna', 'Ben'" in result.stderr
    result = run_lucy("live", "--source", "udp://127.0.0.1:9", "--armature", "Ben")
    assert result.returncode == 2
    assert "--armature 'Ben' needs --rig FILE.blend" in result.stderr


def test_the_bake_take_operator_defaults_to_auto_and_takes_a_failed_bake_back(
    bpy, lucy_rig, ext_module, step_take
):
    bpy.context.view_layer.objects.active = lucy_rig
    assert bpy.ops.lucy.bake_take(filepath=str(step_take)) == {"FINISHED"}
    action = lucy_rig.animation_data.action
    assert json.loads(action["lucy_bake"])["target"] == "ik"  # auto: Lucy's IK controls

    bpy.ops.wm.read_homefile(use_empty=True)
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    holder = build_armature(bpy, "Holder", humanoid("mixamo", "T"))
    copy = arm.pose.bones["mixamorig:LeftHand"].constraints.new("COPY_TRANSFORMS")
    copy.target, copy.subtarget = holder, "mixamorig:LeftHand"
    bpy.context.view_layer.objects.active = arm
    frame_range = (bpy.context.scene.frame_start, bpy.context.scene.frame_end)
    with pytest.raises(RuntimeError) as failed:
        bpy.ops.lucy.bake_take(filepath=str(step_take))
    text = str(failed.value)
    assert text.startswith("Error: rig 'Mixamo': the bake's keys do not move its mapped bones")
    assert "Copy Transforms from mixamorig:LeftHand" in text
    assert arm.animation_data.action is None
    assert not [a for a in bpy.data.actions if a.name == "step"]
    assert (bpy.context.scene.frame_start, bpy.context.scene.frame_end) == frame_range
    assert bpy.ops.lucy.bake_take(filepath=str(step_take), check_bones=False) == {"FINISHED"}
    assert arm.animation_data.action.name == "step"


def test_lucy_live_drives_a_named_rig_without_ik_controls_by_default(bpy, empty_scene, tmp_path):
    build_armature(bpy, "Anna", humanoid("unreal", "A"))
    build_armature(bpy, "Ben", humanoid("mixamo", "T"))
    two = tmp_path / "two.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(two))
    port = _free_udp_port()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {port}\n'
        '[[device]]\nname = "performer"\nurl = "sim://clap?height=1.70&seed=1"\n'
    )
    bridge = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    summary = tmp_path / "live.json"
    try:
        result = run_lucy(
            "live",
            "--source",
            f"udp://127.0.0.1:{port}",
            "--rig",
            str(two),
            "--armature",
            "Ben",
            "--seconds",
            "3",
            "--summary",
            str(summary),
            timeout=300,
        )
    finally:
        bridge.terminate()
        bridge.communicate(timeout=60)
    assert result.returncode == 0, result.stderr[-3000:]
    live = json.loads(summary.read_text())
    # auto (the default): Ben has no IK controls, so his FK bones are driven (an IK drive,
    # the old default, refused every rig but Lucy)
    assert (live["rig"], live["target_asked"], live["target"]) == ("Ben", "auto", "fk")
    assert live["last_error"] == "" and live["applied"] >= 20


def test_the_bake_says_where_its_bone_map_came_from_and_what_it_keyed(
    bpy, empty_scene, ext_module, step_take, tmp_path
):
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    commands = ext_module("addon.commands")
    bake = ext_module("addon.blender.bake")
    bone_map = ext_module("addon.core.bone_map")
    options = bake.BakeOptions(target="auto", fps=FPS, start_frame=1, camera=False)

    def lines(options, **kwargs) -> list[str]:
        said = []
        commands.bake_checked(
            step_take, arm, empty_scene, options, lambda _, text: said.append(text), **kwargs
        )
        return [text for text in said if text.startswith(("rig ", "target "))]

    rig, keyed = lines(options)
    assert rig == (
        "rig 'Mixamo': kind mixamo, bone map detected from its bone names and hierarchy "
        "(not stored), 51 roles"
    )
    assert keyed.startswith("target fk (asked auto): 53 bone(s) keyed: mixamorig:Hips, ")
    assert keyed.endswith(" and 41 more")  # 12 named, the count always said
    assert len(keyed.split(": ")[-1].split(", ")) == 12

    commands.detect_bone_map(arm, report=lambda *_: None)  # kept on the armature
    rig, keyed = lines(bake.BakeOptions(target="fk", fps=FPS, start_frame=1, camera=False))
    assert rig.startswith("rig 'Mixamo': kind mixamo, bone map stored on the armature, ")
    assert keyed.startswith("target fk: 53 bone(s) keyed: ")  # asked what it got

    preset = tmp_path / "map.json"
    commands.save_bone_map(arm, preset, report=lambda *_: None)
    given = bone_map.BoneMap.load(preset)
    with_file = bake.BakeOptions("tables", "auto", FPS, start_frame=1, camera=False, bone_map=given)
    rig, _ = lines(with_file, bone_map_file=preset)
    assert rig.startswith(f"rig 'Mixamo': kind mixamo, bone map from {preset}, 51 roles")
