"""Loud rather than wrong: after a bake, the mapped bones must move with the take.

Real rigs in the real ``bpy``: Lucy (her own IK controls: auto keys them), a Mixamo-named
humanoid (no controls: auto keys its FK bones), the same humanoid with a Copy Transforms
on a hand (the keys cannot show there), and Blender's own generated Rigify rig baked onto
its ``DEF-`` bones (``--target fk``), whose constraints copy its control chain: the check
must pass the first two and fail the others naming the bone, the distance, the frame,
the constraint and what to do. Its cost is measured on a 1-minute take.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from ...bridge_record import record_take
from ...conftest import run_lucy
from ...humanoids import build_armature, feet_from_root, humanoid

pytestmark = pytest.mark.blender

CLAP = "sim://clap?height=1.70&speed=max"
FPS = 30


def _record(out, url: str = CLAP, seconds: float = 4) -> None:
    record_take(url, out, seconds, timeout=180)


@pytest.fixture(scope="module")
def clap_take(tmp_path_factory):
    take = tmp_path_factory.mktemp("check") / "clap.take"
    _record(take)
    return take


def _options(ext_module, target="auto"):
    bake = ext_module("addon.blender.bake")
    return bake.BakeOptions(target=target, fps=FPS, start_frame=1, camera=False)


def _bake_and_check(ext_module, take, arm, scene, target="auto", check=True):
    messages = []
    commands = ext_module("addon.commands")
    result = commands.bake_checked(
        take,
        arm,
        scene,
        _options(ext_module, target),
        lambda level, text: messages.append((level, text)),
        check=check,
    )
    return result, [text for _, text in messages]


def test_a_bake_whose_bones_follow_the_take_passes_and_says_so(
    bpy, lucy_rig, clap_take, ext_module
):
    result, lines = _bake_and_check(ext_module, clap_take, lucy_rig, bpy.context.scene)
    assert json.loads(result.action["lucy_bake"])["target"] == "ik"  # auto: her controls
    assert "rig 'Lucy': kind lucy, bone map detected from its bone names and hierarchy" in (
        "\n".join(lines)
    )
    (checked,) = [line for line in lines if line.startswith("bake check:")]
    assert "5 mapped bones checked at 8 frames, all follow the take" in checked

    bpy.ops.wm.read_homefile(use_empty=True)
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    check = ext_module("addon.blender.bake_check")
    options = _options(ext_module)
    bake = ext_module("addon.blender.bake")
    baked = bake.bake_take(clap_take, arm, bpy.context.scene, options, report=lambda *_: None)
    verdict = check.check_bake(clap_take, arm, bpy.context.scene, options, baked)
    assert verdict.passed and verdict.target == "fk"  # no controls: its FK bones
    assert set(verdict.worst) == set(check.CHECKED_ROLES)
    assert max(d for d, _ in verdict.worst.values()) < 0.01  # m: the keys show as solved
    assert len(verdict.frames) == check.SAMPLES
    assert verdict.frames[0] == 1 and verdict.frames[-1] == baked.frames  # first to last
    verdict.raise_if_failed()  # nothing to raise


def test_feet_hanging_from_the_root_are_placed_at_the_solved_ankles(bpy, ext_module, tmp_path):
    """An IK rig whose export dropped its constraints (Quaternius' glTF: Root > Foot.L):
    the FK bake keys each foot's location in its root's space, so Blender's evaluated
    feet stand at the solved ankles and the check passes."""
    take = tmp_path / "walk.take"
    _record(take, "sim://walk_in_place?height=1.70&speed=max")
    bpy.ops.wm.read_homefile(use_empty=True)
    arm = build_armature(bpy, "Unreal", feet_from_root(humanoid("unreal", "T")))
    assert arm.data.bones["foot_l"].parent.name == "root"
    result, lines = _bake_and_check(ext_module, take, arm, bpy.context.scene)
    (checked,) = [line for line in lines if line.startswith("bake check:")]
    assert "all follow the take" in checked, checked
    located = {
        curve.data_path
        for layer in result.action.layers
        for strip in layer.strips
        for bag in strip.channelbags
        for curve in bag.fcurves
        if curve.data_path.endswith(".location")
    }
    assert {f'pose.bones["foot_{s}"].location' for s in "lr"} <= located
    check = ext_module("addon.blender.bake_check")
    verdict = check.check_bake(take, arm, bpy.context.scene, _options(ext_module), result)
    assert verdict.passed and verdict.target == "fk"
    assert max(verdict.worst[f"foot.{s}"][0] for s in "LR") < 0.01  # m: at the ankles


def test_a_constraint_that_overrides_the_keys_fails_the_bake_with_the_reason(
    bpy, empty_scene, clap_take, ext_module
):
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    holder = build_armature(bpy, "Holder", humanoid("mixamo", "T"))
    copy = arm.pose.bones["mixamorig:LeftHand"].constraints.new("COPY_TRANSFORMS")
    copy.target, copy.subtarget = holder, "mixamorig:LeftHand"  # held at its T-pose rest
    check = ext_module("addon.blender.bake_check")
    before = len(bpy.data.actions)
    with pytest.raises(check.BakeCheckError) as failed:
        _bake_and_check(ext_module, clap_take, arm, empty_scene, target="fk")
    text = str(failed.value)
    assert text.startswith("rig 'Mixamo': the bake's keys do not move its mapped bones: ")
    assert "hand.L (mixamorig:LeftHand) stayed " in text and " m from where the take puts" in text
    assert "its constraints Copy Transforms from mixamorig:LeftHand override the keys" in text
    assert "Bake with --target auto so its controls are keyed, or map the role" in text
    assert "hand.R" not in text  # the free hand follows
    # taken back: the action is gone, the rig has none
    assert len(bpy.data.actions) == before
    assert arm.animation_data.action is None
    # without the check the keys stay (what the user asked for)
    result, lines = _bake_and_check(ext_module, clap_take, arm, empty_scene, "fk", check=False)
    assert arm.animation_data.action == result.action
    assert not any(line.startswith("bake check:") for line in lines)


def test_the_check_costs_little_on_a_minute_long_take(bpy, lucy_rig, ext_module, tmp_path):
    take = tmp_path / "minute.take"
    _record(take, "sim://calisthenics?height=1.70&speed=max", seconds=60)
    bake = ext_module("addon.blender.bake")
    check = ext_module("addon.blender.bake_check")
    options = _options(ext_module)
    started = time.perf_counter()
    baked = bake.bake_take(take, lucy_rig, bpy.context.scene, options, report=lambda *_: None)
    bake_s = time.perf_counter() - started
    verdict = check.check_bake(take, lucy_rig, bpy.context.scene, options, baked)
    print(f"1-minute take: bake {bake_s:.2f} s, check {verdict.seconds:.2f} s")
    assert baked.frames == 60 * FPS + 1
    assert verdict.passed, verdict.failure()
    assert verdict.seconds < 5.0  # one retarget and 8 evaluations, whatever the take's length
    assert bpy.context.scene.frame_current == 1  # the scene's frame is given back


# -- Blender's own generated Rigify rig ----------------------------------------------------


@pytest.fixture(scope="module")
def rigify_file(bpy, lucy_ext, tmp_path_factory):
    """The human metarig and the rig Rigify generates from it, saved (one file, two
    armatures: 'metarig' and 'rig')."""
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.preferences.addon_enable(module="rigify")
    try:
        bpy.ops.object.armature_human_metarig_add()
        bpy.ops.pose.rigify_generate()
        bpy.ops.object.mode_set(mode="OBJECT")
        path = tmp_path_factory.mktemp("rigify") / "rigify.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
    finally:
        bpy.ops.preferences.addon_disable(module="rigify")
    return path


def test_lucy_bake_onto_a_generated_rigify_rig_keys_its_controls_and_passes(
    rigify_file, clap_take, tmp_path
):
    out = tmp_path / "rigify-baked.blend"
    base = ["bake", str(clap_take), "--rig", str(rigify_file), "--out", str(out)]
    # two armatures and none named: refused, listed
    result = run_lucy(*base, "--target", "fk")
    assert result.returncode == 2
    assert result.stderr.strip().endswith(
        "the scene has 2 armatures ('metarig', 'rig'): name the one to drive with --armature NAME"
    ), result.stderr
    result = run_lucy(*base, "--target", "fk", "--armature", "Rig")
    assert result.returncode == 2
    assert "no armature named 'Rig' (--armature); it has 'metarig', 'rig'" in result.stderr
    # fk keys Rigify's FK controls (never its DEF- bones, which its constraints drive), so
    # the DEF- bones move with the take and the check passes
    result = run_lucy(*base, "--target", "fk", "--armature", "rig", "--fps", str(FPS))
    assert result.returncode == 0, result.stderr + result.stdout
    assert "rig 'rig': kind rigify_deform" in result.stdout
    assert "upper_arm_fk.L" in result.stdout and "all follow the take" in result.stdout
    assert out.is_file()


def test_lucy_bake_a_constraint_overrides_fails_loudly_and_saves_nothing(bpy, clap_take, tmp_path):
    """A hand held by a Copy Transforms constraint (a prop-hold set-up) ignores its keys:
    ``lucy bake`` exits 1 naming the bone and the constraint, saves nothing; --no-check
    keeps the bake."""
    bpy.ops.wm.read_homefile(use_empty=True)
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    holder = build_armature(bpy, "Holder", humanoid("mixamo", "T"))
    copy = arm.pose.bones["mixamorig:LeftHand"].constraints.new("COPY_TRANSFORMS")
    copy.target, copy.subtarget = holder, "mixamorig:LeftHand"  # held at its T-pose rest
    rig_file = tmp_path / "held.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(rig_file))
    out = tmp_path / "held-baked.blend"
    base = ["bake", str(clap_take), "--rig", str(rig_file), "--out", str(out)]
    result = run_lucy(*base, "--armature", "Mixamo", "--fps", str(FPS))
    assert result.returncode == 1, result.stderr + result.stdout
    (error,) = result.stderr.strip().splitlines()
    assert error.startswith("lucy bake: error: rig 'Mixamo': the bake's keys do not move")
    assert "hand.L (mixamorig:LeftHand) stayed " in error
    assert "its constraints Copy Transforms from mixamorig:LeftHand override the keys" in error
    assert "target fk (asked auto): " in result.stdout and " bone(s) keyed: " in result.stdout
    assert not out.exists()  # a failed bake saves nothing
    # with --no-check the same bake is kept (and says what it keyed)
    result = run_lucy(*base, "--armature", "Mixamo", "--no-check")
    assert result.returncode == 0, result.stderr + result.stdout
    assert out.is_file() and "bake check" not in result.stdout


def test_the_metarig_of_the_same_file_bakes_and_passes(bpy, rigify_file, clap_take, tmp_path):
    out = tmp_path / "metarig-baked.blend"
    args = ["bake", str(clap_take), "--rig", str(rigify_file), "--out", str(out)]
    result = run_lucy(*args, "--armature", "metarig", "--fps", str(FPS))
    assert result.returncode == 0, result.stderr + result.stdout
    assert "rig 'metarig': kind rigify_metarig" in result.stdout
    assert "target fk (asked auto)" in result.stdout  # a metarig has no IK controls
    assert "all follow the take" in result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert bpy.data.objects["metarig"].animation_data.action is not None
    assert bpy.data.objects["rig"].animation_data is None or (
        bpy.data.objects["rig"].animation_data.action is None
    )
    np.testing.assert_equal(bpy.context.scene.render.fps, FPS)


def test_an_armature_left_in_edit_mode_fails_the_check_saying_so(
    bpy, empty_scene, clap_take, ext_module
):
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    bpy.context.view_layer.objects.active = arm
    bake = ext_module("addon.blender.bake")
    check = ext_module("addon.blender.bake_check")
    options = _options(ext_module, "fk")
    baked = bake.bake_take(clap_take, arm, empty_scene, options, report=lambda *_: None)
    bpy.ops.object.mode_set(mode="EDIT")  # Edit Mode shows the rest, whatever the keys
    try:
        verdict = check.check_bake(clap_take, arm, empty_scene, options, baked)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    assert not verdict.passed
    assert "the armature is in Edit Mode, which shows no pose" in verdict.failure()
    assert verdict.failure().endswith("Switch the armature to Object or Pose Mode and bake again.")


def test_the_checks_forward_kinematics_is_the_poses(bpy, lucy_rig, clap_take, ext_module):
    bake = ext_module("addon.blender.bake")
    check = ext_module("addon.blender.bake_check")
    rig = ext_module("addon.blender.rig_preparation").plan_rig(lucy_rig, "ik")
    take = ext_module("addon.take_io").load_take(clap_take)
    _, pose, *_ = bake.solve_take(take, FPS, rig.character, _options(ext_module), None)
    rows = np.array([0, 7, 60, len(pose) - 1])
    bones = sorted(rig.character.roles.values())  # every role's bone, hips and above too
    np.testing.assert_allclose(
        check.heads_of(pose, rows, bones), pose.bone_heads()[rows][:, bones], atol=1e-12
    )


def test_stop_and_bake_of_a_live_recording_is_checked_too(bpy, empty_scene, ext_module, tmp_path):
    arm = build_armature(bpy, "Mixamo", humanoid("mixamo", "T"))
    holder = build_armature(bpy, "Holder", humanoid("mixamo", "T"))
    copy = arm.pose.bones["mixamorig:LeftHand"].constraints.new("COPY_TRANSFORMS")
    copy.target, copy.subtarget = holder, "mixamorig:LeftHand"
    live = ext_module("addon.blender.live_session")
    check = ext_module("addon.blender.bake_check")
    session = live.LiveSession(arm.name, port=0, target="auto").start()
    config = tmp_path / "studio.toml"
    config.write_text(
        f'[output]\naddress = "127.0.0.1"\nport = {session.receiver.port}\n'
        '[[device]]\nname = "performer"\nurl = "sim://clap?height=1.70&seed=1"\n'
    )
    bridge = subprocess.Popen(
        [sys.executable, "-m", "lucy_live.bridge", "run", "--config", str(config)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    said = []
    try:
        deadline = time.monotonic() + 60
        while session.status.applied < 5 and time.monotonic() < deadline:
            session.tick(empty_scene)
            time.sleep(1 / 60)
        session.start_recording(tmp_path / "live.take")
        while len(session.recording.solved_times_s) < 60 and time.monotonic() < deadline:
            session.tick(empty_scene)
            time.sleep(1 / 30)
        with pytest.raises(check.BakeCheckError) as failed:
            session.stop_recording_and_bake(empty_scene, report=lambda _, t: said.append(t))
    finally:
        session.stop()
        bridge.kill()
        bridge.communicate()
    assert "hand.L (mixamorig:LeftHand) stayed " in str(failed.value)
    assert str(failed.value).endswith(f"The take is kept: {tmp_path / 'live.take'}")
    assert any(t.startswith("bake check: Mixamo: 5 mapped bones checked") for t in said)
    assert arm.animation_data.action is None  # taken back; the take is on disk
    assert (tmp_path / "live.take").stat().st_size > 0
