"""One take of two performers baked onto two rigs in one file: each rig its own action,
from its own performer's frames, with its own profile; frames of an unknown performer id
are counted and never keyed.

The take is written frame by frame as the bridge's several-performer stream sends it
(``tests/cast_takes.py``): two virtual performers of different builds doing different
motions, a frame each per clock cycle at 60 Hz, plus a few frames of a performer id the
cast does not have. The rigs are Lucy and a procedural Mixamo-named humanoid ("Ben").
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ...cast_takes import Performance, cast_entry, write_cast_take
from ...conftest import run_lucy
from ...humanoids import build_armature, humanoid

pytestmark = pytest.mark.blender

FPS = 60
CYCLES = 150  # 2.5 s at 60 Hz
STRAY = {10: 9, 70: 9, 71: 9}  # cycle -> a performer id the cast does not have
URLS = {
    0: "sim://calisthenics?height=1.62&seed=3",
    1: "sim://clap?height=1.84&seed=5",
}
NAMES = {0: "anna", 1: "ben"}


@pytest.fixture(scope="module")
def cast_take(ext_module, tmp_path_factory):
    """The two-performer take and each performer's calibration (the cast's profiles)."""
    performers = ext_module("bridge.performers")
    times = np.arange(CYCLES) / FPS
    played = {i: performers.open_performer(url) for i, url in URLS.items()}
    profiles = {i: p.calibration() for i, p in played.items()}
    header = {
        "cast": [cast_entry(i, NAMES[i], [f"sim-{NAMES[i]}"], profiles[i]) for i in URLS],
        "performers": {f"sim-{NAMES[i]}": profiles[i] for i in URLS},
    }
    path = tmp_path_factory.mktemp("takes") / "duet.take"
    performances = [Performance.of(i, p.sample(times)) for i, p in played.items()]
    written = write_cast_take(
        path,
        ext_module("common.take"),
        ext_module("common.wire"),
        performances,
        header,
        rate_hz=FPS,
        stray=STRAY,
    )
    assert written == 2 * CYCLES + len(STRAY)
    return path, profiles


def _two_rigs(ext_module, bpy):
    """Lucy and Ben in one new file."""
    bpy.ops.wm.read_homefile(use_empty=True)
    lucy = ext_module("rigs.build_lucy").build_lucy_rig(bpy.context.scene)
    ben = build_armature(bpy, "Ben", humanoid("mixamo", "A"))
    return lucy, ben


def _heads(bpy, arm, frames) -> np.ndarray:
    """The evaluated deform bones' heads (armature space, m) at ``frames``: (F, B, 3)."""
    deform = [b.name for b in arm.data.bones if b.use_deform]
    out = []
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        out.append([np.array(arm.pose.bones[name].head) for name in deform])
    return np.array(out), deform


def _solved_heads(ext_module, take, arm, performer, frames, deform) -> np.ndarray:
    """The core's pose of ``performer``'s frames on ``arm``'s character (what its keys
    must show): bone heads (F, B, 3) in armature space."""
    bake = ext_module("addon.blender.bake")
    character = ext_module("addon.blender.rig_preparation").plan_rig(arm, "fk").character
    arrays = ext_module("addon.take_io").load_take(take, performer=performer)
    options = bake.BakeOptions(target="fk", fps=FPS, performer=performer)
    _, pose, _, _, _ = bake.solve_take(arrays, FPS, character, options, None)
    heads = pose.bone_heads()
    names = list(character.bone_names)
    return np.array([[heads[f - 1, names.index(n)] for n in deform] for f in frames])


def test_one_take_bakes_onto_two_rigs_each_from_its_own_performer(bpy, ext_module, cast_take):
    take, profiles = cast_take
    bake = ext_module("addon.blender.bake")
    lucy, ben = _two_rigs(ext_module, bpy)
    scene = bpy.context.scene
    messages = []

    def report(level, message):
        messages.append((level, message))

    first = bake.bake_take(
        take, lucy, scene, bake.BakeOptions(target="fk", fps=FPS, performer=0), report
    )
    second = bake.bake_take(
        take, ben, scene, bake.BakeOptions(target="fk", fps=FPS, performer=1, camera=False), report
    )
    # each rig its own action, named after the take and its performer, in its own slot
    assert (first.action.name, second.action.name) == ("duet anna", "duet ben")
    for arm, result in ((lucy, first), (ben, second)):
        action = result.action
        assert arm.animation_data.action == action and len(action.slots) == 1
        assert arm.animation_data.action_slot == action.slots[0]
        # 2.5 s on the 60 fps grid, less the last when its capture time rounds down a ns
        assert result.frames in (CYCLES - 1, CYCLES) and result.unknown_frames == len(STRAY)
        stored = json.loads(action["lucy_bake"])
        assert (stored["performer"], stored["performer_name"]) == (
            result.performer,
            NAMES[result.performer],
        )
        # the profile is that performer's cast entry's
        profile = json.loads(action["lucy_profile"])
        assert profile["height"] == pytest.approx(profiles[result.performer]["height"])
    assert first.action.slots[0] != second.action.slots[0]
    # the studio camera once, from the first bake
    assert first.camera_action is not None and second.camera_action is None
    assert [a.name for a in bpy.data.actions if "camera" in a.name] == ["duet camera"]
    # the stray frames: counted and said, never baked
    warnings = [m for level, m in messages if level == "WARNING"]
    assert sum("3 frames of unknown performer ids {9} skipped" in m for m in warnings) == 2

    # Each rig follows its own performer: its keys show the core's pose of that
    # performer's frames, and the other performer's motion is far from it.
    frames = (1, 40, 80, 120, first.frames)
    for arm, own, other in ((lucy, 0, 1), (ben, 1, 0)):
        shown, deform = _heads(bpy, arm, frames)
        mine = _solved_heads(ext_module, take, arm, own, frames, deform)
        theirs = _solved_heads(ext_module, take, arm, other, frames, deform)
        assert np.abs(shown - mine).max() < 1e-3, arm.name
        hand = next(i for i, n in enumerate(deform) if "hand" in n.lower())
        paths_apart = np.linalg.norm(shown[:, hand] - theirs[:, hand], axis=1).max()
        assert paths_apart > 0.1, (arm.name, paths_apart)


def test_a_performer_the_take_lacks_is_refused_naming_the_ids_it_has(
    bpy, ext_module, lucy_rig, cast_take
):
    take, _ = cast_take
    bake = ext_module("addon.blender.bake")
    with pytest.raises(bake.BakeError) as error:
        bake.bake_take(take, lucy_rig, bpy.context.scene, bake.BakeOptions(performer=9))
    assert "performer 9 is not in the take's cast" in str(error.value)
    assert "performers 0 ('anna'), 1 ('ben')" in str(error.value)
    assert lucy_rig.animation_data is None or lucy_rig.animation_data.action is None
    with pytest.raises(bake.BakeError, match=r"expected a performer id 0\.\.254"):
        bake.BakeOptions(performer=255).check()


def test_bake_operator_bakes_the_performer_asked_for(bpy, ext_module, cast_take):
    take, _ = cast_take
    lucy, ben = _two_rigs(ext_module, bpy)
    bpy.context.view_layer.objects.active = ben
    result = bpy.ops.lucy.bake_take(filepath=str(take), target="fk", fps=FPS, performer=1)
    assert result == {"FINISHED"}
    action = ben.animation_data.action
    assert action.name == "duet ben" and json.loads(action["lucy_bake"])["performer"] == 1
    assert lucy.animation_data is None or lucy.animation_data.action is None


def _keys(action) -> dict[str, np.ndarray]:
    """Every F-curve's key values of ``action``'s first slot, by (data path, index)."""
    bag = action.layers[0].strips[0].channelbag(action.slots[0])
    out = {}
    for curve in bag.fcurves:
        values = np.empty(2 * len(curve.keyframe_points), dtype=np.float32)
        curve.keyframe_points.foreach_get("co", values)
        out[f"{curve.data_path}[{curve.array_index}]"] = values[1::2]
    return out


def test_lucy_bake_binds_performers_to_the_armatures_of_one_file(
    bpy, ext_module, cast_take, tmp_path
):
    take, _ = cast_take
    bake = ext_module("addon.blender.bake")
    lucy, ben = _two_rigs(ext_module, bpy)
    rigs = tmp_path / "two.blend"
    ext_module("addon.commands").save_blend(rigs)
    # the keys each performer gives each rig alone, to hold the command's to
    expected = {}
    for arm, performer in ((lucy, 0), (ben, 1)):
        options = bake.BakeOptions(target="fk", fps=FPS, performer=performer, camera=False)
        expected[arm.name] = _keys(bake.bake_take(take, arm, bpy.context.scene, options).action)

    out = tmp_path / "duet.blend"
    args = ["bake", str(take), "--rig", str(rigs), "--out", str(out), "--target", "fk"]
    result = run_lucy(*args, "--fps", str(FPS), "--bind", "1=Ben", "--bind", "0=Lucy")
    assert result.returncode == 0, result.stderr + result.stdout
    assert result.stdout.count("3 frames of unknown performer ids {9} skipped") == 2
    bpy.ops.wm.open_mainfile(filepath=str(out))
    for name, performer in (("Lucy", 0), ("Ben", 1)):
        action = bpy.data.objects[name].animation_data.action
        assert action.name == f"duet {NAMES[performer]}"
        assert json.loads(action["lucy_bake"])["performer"] == performer
        got = _keys(action)
        assert got.keys() == expected[name].keys()
        for path, values in expected[name].items():
            np.testing.assert_array_equal(got[path], values, err_msg=path)
    assert [a.name for a in bpy.data.actions if "camera" in a.name] == ["duet camera"]

    # a performer the take lacks, or an armature the file lacks, in the second pair:
    # refused before anything is baked, nothing saved
    for bind, why in (
        ("5=Lucy", "performer 5 is not in the take's cast; it has performers 0 ('anna'), 1"),
        ("0=Nobody", "no armature named 'Nobody' in the scene (--bind); it has"),
    ):
        bad = tmp_path / f"bad-{bind[0]}.blend"
        result = run_lucy(*args[:4], "--out", str(bad), "--bind", "1=Ben", "--bind", bind)
        assert result.returncode == 2 and why in result.stderr, result.stderr
        assert not bad.exists()
