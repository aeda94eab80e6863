"""Baking onto a hand-made rig with its own IK constraints: a mannequin-named skeleton
(``tests/humanoids.py``) given IK constraints on its forearms and shins, with target and
pole bones. The default target (auto) drives its IK targets and poles: they are keyed,
each constraint's influence keyed 1, and the mapped hands and feet move with the take
(where the FK bake of the same rig puts them, within 1 cm; 0.03 mm measured)."""

from __future__ import annotations

import numpy as np
import pytest

from ...bridge_record import record_take
from ...humanoids import build_armature, humanoid
from .test_bake_any_rig import STEP_URL, TAKE_SECONDS

pytestmark = pytest.mark.blender

FPS = 30
LIMBS = {  # lower bone -> (end bone, IK target, pole, pole direction from the joint)
    "lowerarm_l": ("hand_l", "ik_hand_l", "pole_elbow_l", (0, 0.4, 0)),
    "lowerarm_r": ("hand_r", "ik_hand_r", "pole_elbow_r", (0, 0.4, 0)),
    "calf_l": ("foot_l", "ik_foot_l", "pole_knee_l", (0, -0.4, 0)),
    "calf_r": ("foot_r", "ik_foot_r", "pole_knee_r", (0, -0.4, 0)),
}


def _rest_error(bpy, arm, lower: str) -> float:
    bpy.context.view_layer.update()
    pose, rest = arm.pose.bones[lower], arm.data.bones[lower]
    return float((pose.head - rest.head_local).length + (pose.tail - rest.tail_local).length)


def _own_ik_rig(bpy):
    """The mannequin with IK constraints whose pole angle keeps the rest pose at rest."""
    from mathutils import Vector

    arm = build_armature(bpy, "own_ik", humanoid("unreal", "A"))
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    edit = arm.data.edit_bones
    for lower, (end, target, pole, direction) in LIMBS.items():
        hand = edit[end]
        t = edit.new(target)
        t.head, t.tail = hand.head.copy(), hand.head + Vector((0, 0, 0.08))
        p = edit.new(pole)
        p.head = edit[lower].head + Vector(direction)
        p.tail = p.head + Vector((0, 0, 0.05))
        for bone in (t, p):
            bone.use_deform = False
    bpy.ops.object.mode_set(mode="OBJECT")
    for lower, (_, target, pole, _) in LIMBS.items():
        c = arm.pose.bones[lower].constraints.new("IK")
        c.target, c.subtarget = arm, target
        c.pole_target, c.pole_subtarget = arm, pole
        c.chain_count = 2
        best = min(
            (-90.0, 0.0, 90.0, 180.0),
            key=lambda angle: (
                setattr(c, "pole_angle", np.radians(angle)),
                _rest_error(bpy, arm, lower),
            )[1],
        )
        c.pole_angle = np.radians(best)
        assert _rest_error(bpy, arm, lower) < 1e-3
    return arm


@pytest.fixture(scope="module")
def step_take(tmp_path_factory):
    path = tmp_path_factory.mktemp("takes") / "step.take"
    record_take(STEP_URL, path, TAKE_SECONDS, timeout=120)
    return path


def test_a_rig_with_its_own_ik_is_baked_onto_its_ik_targets(bpy, lucy_ext, ext_module, step_take):
    bpy.ops.wm.read_homefile(use_empty=True)
    arm = _own_ik_rig(bpy)
    preparation = ext_module("addon.blender.rig_preparation")
    rig = preparation.plan_rig(arm, "auto")
    assert (rig.target, rig.controls_kind) == ("ik", "ik-constraints")
    targets = [t for _, t, _, _ in LIMBS.values()]
    poles = [p for _, _, p, _ in LIMBS.values()]
    assert set(targets + poles) <= set(rig.keyed_controls)
    assert not {"lowerarm_l", "upperarm_l", "calf_r", "thigh_r"} & set(rig.keyed_controls)
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    ends = [end for end, _, _, _ in LIMBS.values()]
    rest = np.array([np.array(arm.data.bones[e].head_local) for e in ends])
    heads = {}
    for target in ("auto", "fk"):
        options = bake.BakeOptions(target=target, fps=FPS, start_frame=1)
        result = bake.bake_take(step_take, arm, scene, options, report=lambda *_: None)
        bag = ext_module("addon.blender.action_writer").channelbag_for(arm)
        influence = bag.fcurves.find('pose.bones["calf_l"].constraints["IK"].influence')
        assert influence is not None and influence.evaluate(1) == (1.0 if target == "auto" else 0.0)
        located = {c.data_path for c in bag.fcurves if c.data_path.endswith(".location")}
        assert ('pose.bones["ik_hand_l"].location' in located) == (target == "auto")
        got = []
        for frame in range(1, result.frames + 1, 6):
            scene.frame_set(frame)
            got.append([np.array(arm.matrix_world @ arm.pose.bones[e].head) for e in ends])
        heads[target] = np.array(got)
    from mathutils import Vector

    world_rest = np.array([np.array(arm.matrix_world @ Vector(r)) for r in rest])
    moved = np.linalg.norm(heads["auto"] - world_rest, axis=-1).max()
    assert moved > 0.1, f"the hands and feet moved {moved:.3f} m at most"
    apart = np.linalg.norm(heads["auto"] - heads["fk"], axis=-1)
    assert apart.max() < 0.01, f"IK and FK ends {apart.max() * 100:.1f} cm apart at worst"
