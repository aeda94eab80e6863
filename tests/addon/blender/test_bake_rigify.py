"""Baking onto a rig Rigify generated (Blender's bundled Rigify, its human metarig): the
take is keyed on the rig's controls, never on its constraint-driven DEF- bones, and the
DEF- bones move with it.

The rig is generated once for the module (many seconds). A real CMU take (14_05) is baked
with the default target (auto: Rigify's IK controls) and with fk (its FK controls): the
evaluated DEF- hands of the two bakes agree within 2 cm and move far from rest; every
DEF- head of the FK bake is the solved one (under 1 cm), of the IK bake within 4 cm; the
switches (``IK_FK``: 0 IK, 1 FK) are keyed to the target. A real bridge stream drives
the same rig live.
"""

from __future__ import annotations

import numpy as np
import pytest

from ...bridge_record import UNTIL_ENDED_S, record_take, run_one_performer_bridge, stream_until
from ...conftest import mocap_clip_or_skip
from .test_bake_any_rig import TAKE_SECONDS

pytestmark = pytest.mark.blender

CLIP = "cmu_daz/14_05.bvh"
FPS = 30


@pytest.fixture(scope="module")
def rigify_rig(bpy, lucy_ext, tmp_path_factory):
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.preferences.addon_enable(module="rigify")
    bpy.ops.object.armature_human_metarig_add()
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.ops.pose.rigify_generate()
    rig = bpy.context.view_layer.objects.active
    assert rig.name == "rig" and "DEF-upper_arm.L" in rig.pose.bones
    yield rig
    bpy.ops.preferences.addon_disable(module="rigify")


@pytest.fixture(scope="module")
def cmu_take(tmp_path_factory):
    clip = mocap_clip_or_skip(CLIP)
    path = tmp_path_factory.mktemp("takes") / "14_05.take"
    record_take(f"bvh://{clip}?speed=max", path, TAKE_SECONDS, timeout=120)
    return path


BODY = ("hips", "spine", "chest", "neck", "head", "shoulder", "upper_arm", "forearm", "hand")
BODY += ("thigh", "shin", "foot", "toe")


def _head_errors(bpy, rig, ext_module, take, options, frames) -> dict[str, float]:
    """Each body role's worst distance (m) between its evaluated DEF- bone head and the
    solved character pose's, over ``frames`` (the bake's own solve, armature space)."""
    bake = ext_module("addon.blender.bake")
    plan = ext_module("addon.blender.rig_preparation").plan_rig(rig, options.target)
    character = plan.character
    tables = ext_module("addon.blender.tables_editor").tables_from_armature(rig)
    arrays = ext_module("addon.take_io").load_take(take)
    _, pose, _, _, _ = bake.solve_take(arrays, FPS, character, options, tables)
    heads = character.frame.points_to_armature(pose.bone_heads())
    roles = {
        role: character.bone_names[i]
        for role, i in character.roles.items()
        if role.split(".")[0] in BODY
    }
    worst = dict.fromkeys(roles, 0.0)
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        for role, bone in roles.items():
            got = np.array(rig.pose.bones[bone].head)
            error = float(np.linalg.norm(got - heads[frame - 1, character.bone_names.index(bone)]))
            worst[role] = max(worst[role], error)
    return worst


def _hands(bpy, rig, frames):
    scene = bpy.context.scene
    out = []
    for frame in frames:
        scene.frame_set(frame)
        out.append([np.array(rig.pose.bones[f"DEF-hand.{s}"].head) for s in "LR"])
    return np.array(out)


def test_rigify_is_driven_through_its_controls_ik_by_default(bpy, rigify_rig, ext_module):
    preparation = ext_module("addon.blender.rig_preparation")
    rig = preparation.plan_rig(rigify_rig, "auto")
    assert rig.target == "ik" and rig.controls_kind == "rigify"
    assert rig.unmatched == ()
    assert {"hand_ik.L", "foot_ik.R", "thigh_ik_target.L", "torso"} <= set(rig.keyed_controls)
    assert not any(n.startswith(("DEF-", "ORG-", "MCH-")) for n in rig.keyed_controls)
    fk = preparation.plan_rig(rigify_rig, "fk")
    assert fk.target == "fk" and "upper_arm_fk.L" in fk.keyed_controls
    assert "hand_ik.L" not in fk.keyed_controls


def test_rigify_bakes_move_its_def_bones_with_the_take(bpy, rigify_rig, cmu_take, ext_module):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    rest = np.array([np.array(rigify_rig.data.bones[f"DEF-hand.{s}"].head_local) for s in "LR"])
    hands, results = {}, {}
    for target in ("auto", "fk"):
        options = bake.BakeOptions(target=target, fps=FPS, start_frame=1)
        result = bake.bake_take(cmu_take, rigify_rig, scene, options, report=lambda *_: None)
        results[target] = result
        frames = range(1, result.frames + 1, 5)
        hands[target] = _hands(bpy, rigify_rig, frames)
        errors = _head_errors(bpy, rigify_rig, ext_module, cmu_take, options, frames)
        # FK: every control at its bone's head, so each DEF- head is the solved one (0.0 mm
        # measured); IK: the limbs hang from the rig's own shoulder and hip attachment,
        # which the character read from this rig places up to 1.8 cm off, and the knees
        # follow (3.0 cm measured); the hands and feet are at the solved ones
        bound = {"fk": 0.01, "auto": 0.04}[target]
        assert max(errors.values()) < bound, {r: round(e * 1000, 1) for r, e in errors.items()}
        if target == "auto":
            assert max(errors[f"{e}.{s}"] for e in ("hand", "foot") for s in "LR") < 0.015
        bag = ext_module("addon.blender.action_writer").channelbag_for(rigify_rig)
        paths = {c.data_path for c in bag.fcurves}
        assert not any('"DEF-' in p for p in paths)
        switch = bag.fcurves.find('pose.bones["upper_arm_parent.L"]["IK_FK"]')
        assert switch is not None
        assert switch.evaluate(1) == (0.0 if target == "auto" else 1.0)
    assert results["auto"].target == "ik" and results["auto"].controls_kind == "rigify"
    assert results["fk"].target == "fk"
    # the DEF- hands really move (a keyed DEF- bone would stay at rest)...
    moved = np.linalg.norm(hands["fk"] - rest, axis=-1).max()
    assert moved > 0.2, f"the DEF- hands moved {moved:.3f} m at most"
    # ...and the IK bake puts them where the FK bake does, within 2 cm
    apart = np.linalg.norm(hands["auto"] - hands["fk"], axis=-1)
    assert apart.max() < 0.02, f"IK and FK hands {apart.max() * 100:.1f} cm apart at worst"


def test_a_bridge_stream_drives_rigify_live_through_its_controls(
    bpy, rigify_rig, tmp_path, ext_module
):
    """The live session prepares the rig as the bake does (auto: Rigify's IK controls),
    sets its switches, and the real bridge's stream moves its DEF- hands."""
    import time

    if rigify_rig.animation_data is not None:
        rigify_rig.animation_data.action = None  # a bake's action would override the pose
    live = ext_module("addon.blender.live_session")
    scene = bpy.context.scene
    bpy.context.view_layer.update()
    rest = np.array(rigify_rig.pose.bones["DEF-hand.L"].head)
    session = live.LiveSession(rigify_rig.name, port=0).start()
    # Streams until 10 poses are applied and the hand has moved: on a loaded machine the
    # performer's profile (the bridge's status, every 0.5 s) and the rig's first solve
    # (seconds) took up most of a 3 s stream (4 poses applied of the 10 needed).
    process = run_one_performer_bridge(
        tmp_path, session.receiver.port, "sim://calisthenics?height=1.70&seed=1", UNTIL_ENDED_S
    )
    moved = 0.0
    ticks = 0

    def tick():
        nonlocal moved, ticks
        session.tick(scene)
        ticks += 1
        if ticks % 10 == 0:  # the evaluation of a 700-bone rig is slow: now and then
            bpy.context.view_layer.update()
            head = np.array(rigify_rig.pose.bones["DEF-hand.L"].head)
            moved = max(moved, float(np.linalg.norm(head - rest)))
        time.sleep(1 / 60)

    try:
        stream_until(
            process,
            tick,
            lambda: session.status.applied >= 10 and moved > 0.1,
            "10 poses applied and the DEF- hand moved 0.1 m",
        )
    finally:
        session.stop()
    assert session.status.last_error == ""
    assert session.status.applied >= 10, session.status
    prepared = session.characters[0].prepared
    assert (prepared.target, prepared.rig.controls_kind) == ("ik", "rigify")
    assert rigify_rig.pose.bones["upper_arm_parent.L"]["IK_FK"] == 0.0
    assert bool(rigify_rig.pose.bones["thigh_parent.R"]["pole_vector"])
    assert moved > 0.1, f"the DEF- hand moved {moved:.3f} m at most"
