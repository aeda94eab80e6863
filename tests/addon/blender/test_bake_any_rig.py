"""Baking onto rigs that are not Lucy: mapped with no manual step, claps stay claps.

Each rig kind is built once for the module with the real ``bpy``: Rigify's human
metarig (Rigify's own operator), a CMU clip through Blender's own BVH importer, and
Mixamo (stored as an FBX import stores it: centimetres, Y up, the object turned and
scaled), Unreal mannequin, VRoid and meaningless names built procedurally, in T- and
A-pose rests. A 10 s ``sim://clap`` take is baked onto each with the FK target; at the
performer's clap contact frames the character's palms must meet, and its planted feet
must not slide. Positions are read from Blender's evaluated pose (``PoseBone.matrix``).
"""

from __future__ import annotations

import numpy as np
import pytest

from ...bridge_record import record_take
from ...conftest import mocap_clip_or_skip
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender

TAKE_URL = "sim://clap?height=1.70&speed=max"
STEP_URL = "sim://step?height=1.70&speed=max"  # steps on the spot: feet lift and replant
TAKE_SECONDS = 10
FPS = 60  # the take's own rate: scene frames are the performer's frames
BVH_CLIP = "cmu_daz/14_05.bvh"
PROCEDURAL = {  # name -> (kind, rest pose, stored as an FBX import)
    "mixamo": ("mixamo", "T", True),
    "unreal": ("unreal", "A", False),
    "vrm": ("vrm", "T", False),
    "unnamed": ("unnamed", "A", False),
}
KINDS = ("rigify", "bvh", *PROCEDURAL)
EXPECTED_KIND = {
    "rigify": "rigify_metarig",
    "bvh": "bvh_daz",
    "mixamo": "mixamo",
    "unreal": "unreal",
    "vrm": "vrm",
    "unnamed": "hierarchy",
}
SAMPLE_EVERY = 10  # planted frames checked for sliding (the claps are all checked)


def _record(out, url: str = TAKE_URL) -> None:
    record_take(url, out, TAKE_SECONDS, timeout=120)


def _landmark_world(arm, character, name: str) -> np.ndarray:
    """The evaluated world position of a landmark carried by its bone."""
    from mathutils import Vector

    i = character.landmark_names.index(name)
    bone = character.bone_names[character.landmark_bones[i]]
    rest = character.frame.points_to_armature(character.landmark_rest[i])
    local = arm.data.bones[bone].matrix_local.inverted() @ Vector(tuple(rest))
    return np.array(arm.matrix_world @ (arm.pose.bones[bone].matrix @ local))


def _bend(arm, forearm: str, hand: str) -> float:
    """Degrees between the evaluated forearm's and hand's world directions, less the
    same angle at rest (0 when the wrist is as straight as the rig's rest)."""
    bones = arm.data.bones

    def axis(matrix):
        return np.array(matrix.col[1][:3]) / np.linalg.norm(matrix.col[1][:3])

    rest = np.dot(axis(bones[forearm].matrix_local), axis(bones[hand].matrix_local))
    posed = np.dot(axis(arm.pose.bones[forearm].matrix), axis(arm.pose.bones[hand].matrix))
    return float(np.degrees(np.arccos(np.clip(posed, -1, 1)) - np.arccos(np.clip(rest, -1, 1))))


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    runs, start = [], None
    for i, flag in enumerate([*flags, False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            runs.append((start, i))
            start = None
    return runs


@pytest.fixture(scope="module")
def baked(bpy, lucy_ext, ext_module, tmp_path_factory):
    """Every rig kind built into one file, detected, baked and measured (module scope:
    each rig is built and baked once)."""
    take = tmp_path_factory.mktemp("takes") / "clap.take"
    _record(take)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    rigs = {}
    bpy.ops.preferences.addon_enable(module="rigify")
    bpy.ops.object.armature_human_metarig_add()
    rigs["rigify"] = bpy.context.object
    try:
        clip = mocap_clip_or_skip(BVH_CLIP)
    except pytest.skip.Exception:
        clip = None
    if clip is not None:
        # CMU's DAZ conversion is in centimetres: the importer's Scale makes it metres.
        bpy.ops.import_anim.bvh(filepath=str(clip), global_scale=0.01)
        rigs["bvh"] = bpy.context.object
    for name, (kind, pose, fbx) in PROCEDURAL.items():
        rigs[name] = build_armature(bpy, name, humanoid(kind, pose, fbx))
    adapter = ext_module("addon.blender.character")
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target="fk", fps=FPS, start_frame=1)
    out = {}
    for name, arm in rigs.items():
        detection = adapter.detect_armature_bone_map(arm)
        result = bake.bake_take(take, arm, scene, options, report=lambda *_: None)
        out[name] = {
            "arm": arm,
            "detection": detection,
            "character": adapter.character_from_armature(arm),
            "result": result,
            "assigned": (arm.animation_data.action, arm.animation_data.action_slot),
        }
    frames = out["rigify"]["result"].frames
    take_arrays = ext_module("addon.take_io").load_take(take)
    performer = ext_module("bridge.performers").open_performer(TAKE_URL)
    truth = performer.ground_truth(take_arrays.times_s[0] + np.arange(frames) / FPS)
    claps = np.flatnonzero(truth.contacts["LM-palm.L~LM-palm.R"])
    planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
    checked = set(claps.tolist())
    for side in range(2):
        for start, end in _runs(planted[:, side]):
            checked.update(range(start, end, SAMPLE_EVERY))
            checked.add(end - 1)
    names = ("LM-palm.L", "LM-palm.R", "LM-sole.L", "LM-sole.R")
    positions = {name: np.full((frames, 4, 3), np.nan) for name in rigs}
    wrists = {name: np.full((frames, 2), np.nan) for name in rigs}
    for frame in sorted(checked):
        scene.frame_set(frame + 1)
        for name, arm in rigs.items():
            character = out[name]["character"]
            for k, lm in enumerate(names):
                positions[name][frame, k] = _landmark_world(arm, character, lm)[:3]
            bones = out[name]["detection"].bone_map.bones
            for k, side in enumerate("LR"):
                wrists[name][frame, k] = _bend(arm, bones[f"forearm.{side}"], bones[f"hand.{side}"])
    for name in rigs:
        out[name]["positions"] = positions[name]
        out[name]["wrists"] = wrists[name]

    # A second take, stepping on the spot, re-baked onto every rig: the soles only.
    step = take.with_name("step.take")
    _record(step, STEP_URL)
    for arm in rigs.values():
        bake.bake_take(step, arm, scene, options, report=lambda *_: None)
    truth = (
        ext_module("bridge.performers")
        .open_performer(STEP_URL)
        .ground_truth(
            ext_module("addon.take_io").load_take(step).times_s[0] + np.arange(frames) / FPS
        )
    )
    step_planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
    checked = set()
    for side in range(2):
        for start, end in _runs(step_planted[:, side]):
            checked.update(range(start, end, SAMPLE_EVERY // 2))
            checked.add(end - 1)
    soles = {name: np.full((frames, 2, 3), np.nan) for name in rigs}
    for frame in sorted(checked):
        scene.frame_set(frame + 1)
        for name, arm in rigs.items():
            for k, lm in enumerate(("LM-sole.L", "LM-sole.R")):
                soles[name][frame, k] = _landmark_world(arm, out[name]["character"], lm)[:3]
    for name in rigs:
        out[name]["step_soles"] = soles[name]
    yield {"rigs": out, "claps": claps, "planted": planted, "step_planted": step_planted}
    bpy.ops.preferences.addon_disable(module="rigify")


def _rig(baked, name):
    if name not in baked["rigs"]:
        pytest.skip(f"rig {name!r} not built (its source data is missing)")
    return baked["rigs"][name]


@pytest.mark.parametrize("name", KINDS)
def test_the_rig_is_mapped_with_no_manual_step(baked, name, ext_module):
    rig = _rig(baked, name)
    detection = rig["detection"]
    assert detection.complete, detection.describe()
    assert detection.bone_map.kind == EXPECTED_KIND[name]
    character = rig["character"]
    action, slot = rig["assigned"]
    assert action == rig["result"].action and slot == action.slots[0]
    # the standing character is the right size whatever the armature's units
    assert 1.5 < character.height < 2.1, character.height


@pytest.mark.parametrize("name", KINDS)
def test_palms_meet_at_the_performers_claps(baked, name):
    rig = _rig(baked, name)
    claps = baked["claps"]
    assert len(claps) > 30, "the take has clap contact frames"
    p = rig["positions"]
    gaps = np.linalg.norm(p[claps, 0] - p[claps, 1], axis=-1)
    print(f"\n{name}: palm gap at {len(claps)} clap frames: max {gaps.max() * 1000:.1f} mm")
    assert gaps.max() < 0.02, f"{name}: palms {gaps.max() * 100:.1f} cm apart at a clap"
    # and they do part between claps (the check above is not trivially met)
    apart = np.setdiff1d(np.flatnonzero(~np.isnan(p[:, 0, 0])), claps)
    assert np.linalg.norm(p[apart, 0] - p[apart, 1], axis=-1).max() > 0.1


@pytest.mark.parametrize("take", ["clap", "step"])
@pytest.mark.parametrize("name", KINDS)
def test_planted_feet_do_not_slide(baked, name, take):
    rig = _rig(baked, name)
    if take == "clap":
        planted, soles = baked["planted"], rig["positions"][:, 2:4]
    else:
        planted, soles = baked["step_planted"], rig["step_soles"]
    frame = rig["character"].frame
    arm = rig["arm"]
    worst = 0.0
    runs = 0
    for side in range(2):
        for start, end in _runs(planted[:, side]):
            sole = soles[start:end, side]
            sole = sole[~np.isnan(sole[:, 0])]
            worst = max(worst, float(np.linalg.norm(sole[:, :2] - sole[0, :2], axis=-1).max()))
            runs += 1
            # on the character's floor: world -> armature -> character frame height
            world_to_arm = np.linalg.inv(np.array(arm.matrix_world))
            local = sole @ world_to_arm[:3, :3].T + world_to_arm[:3, 3]
            heights = frame.points_to_character(local)[:, 2]
            # within 3 cm: the simulated performer plants its left foot a little tilted,
            # which lifts the sole point 1.5 cm on Lucy (1.05 m) and 2.2 cm on these rigs
            assert np.abs(heights).max() < 0.03, f"{name}: a planted sole is off the floor"
    print(f"\n{name} {take}: planted sole slide over {runs} runs: max {worst * 1000:.2f} mm")
    assert runs >= 2
    assert worst < 0.01, f"{name}: a planted foot slid {worst * 100:.1f} cm"


@pytest.mark.parametrize("name", ["rigify", "bvh"])
def test_the_hierarchy_alone_finds_the_body(baked, name, ext_module):
    """Names ignored, the walk from the hips finds what the names found."""
    rig = _rig(baked, name)
    adapter = ext_module("addon.blender.character")
    bone_map = ext_module("addon.core.bone_map")
    required = ext_module("addon.core.character").REQUIRED_ROLES
    skeleton = adapter.rest_skeleton(rig["arm"])
    walked = bone_map.map_by_hierarchy(skeleton.parents, skeleton.heads, skeleton.tails)
    by_name = rig["detection"].bone_map.bones
    for role in required:
        assert skeleton.names[walked[role]] == by_name[role], role


def test_t_and_a_pose_rests_bend_the_wrists_alike(baked):
    """The same body resting in a T-pose (VRoid, Mixamo) and an A-pose (Unreal) bends
    its wrists the same: the rest pose is handled through the bones' rest orientations,
    not taken for the performer's reference pose (which would bend a T-pose wrist by
    some 100 degrees)."""
    t_pose = baked["rigs"]["vrm"]["wrists"]
    sampled = ~np.isnan(t_pose[:, 0])
    for name in ("mixamo", "unreal"):
        other = baked["rigs"][name]["wrists"]
        difference = np.abs(other[sampled] - t_pose[sampled]).max()
        assert difference < 1.0, f"{name}: wrists differ by {difference:.1f} degrees"
    assert np.abs(t_pose[sampled]).max() < 90.0
