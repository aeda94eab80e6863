"""Baking recorded takes onto Lucy: the saved action reproduces the live pose."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ...bridge_record import record_take
from ...conftest import mocap_clip_or_skip, run_lucy
from ...ports import private_emulated_studio
from ...wire_v1 import v1_from_v2

pytestmark = pytest.mark.blender

BVH_CLIP = "cmu_daz/14_05.bvh"  # hand to mouth (SOURCES.md)


def record(url: str, out, seconds: float) -> None:
    """A real take, recorded by the bridge's own command."""
    record_take(url, out, seconds, timeout=120)


@pytest.fixture(scope="module")
def sim_take(tmp_path_factory):
    path = tmp_path_factory.mktemp("takes") / "calisthenics.take"
    record("sim://calisthenics?height=1.62&seed=3&speed=max", path, 3.0)
    return path


@pytest.fixture(scope="module")
def bvh_take(tmp_path_factory):
    clip = mocap_clip_or_skip(BVH_CLIP)
    path = tmp_path_factory.mktemp("takes") / "14_05.take"
    record(f"bvh://{clip}?speed=max", path, 2.5)
    return path


def _live_heads(bake, ext_module, take, arm, options, fps):
    """The core's pose for the take, as live driving would apply it (armature space)."""
    character = ext_module("addon.blender.character").character_from_armature(arm)
    arrays = ext_module("addon.take_io").load_take(take)
    _, pose, _, _, _ = bake.solve_take(arrays, fps, character, options, options.tables)
    names = list(character.bone_names)
    return pose, names


def _compare(bpy, arm, pose, names, frames, tolerance):
    scene = bpy.context.scene
    heads = pose.bone_heads()
    worst = 0.0
    deform = [b.name for b in arm.data.bones if b.use_deform]
    for frame in frames:
        scene.frame_set(frame)
        for name in deform:
            got = np.array(arm.pose.bones[name].head)
            worst = max(worst, float(np.linalg.norm(got - heads[frame - 1, names.index(name)])))
    assert worst < tolerance, f"worst bone-head error {worst * 1000:.2f} mm"
    return worst


@pytest.mark.parametrize("target", ["fk", "ik"])
def test_sim_take_bakes_to_the_live_pose(bpy, lucy_rig, ext_module, sim_take, target):
    bake = ext_module("addon.blender.bake")
    # the sim take's timecode runs from 00:00:00:00 at 30: --start-frame 1 keys it from 1
    options = bake.BakeOptions(target=target, fps=30, start_frame=1)
    result = bake.bake_take(sim_take, lucy_rig, bpy.context.scene, options)
    action = lucy_rig.animation_data.action
    assert action == result.action and lucy_rig.animation_data.action_slot == action.slots[0]
    assert action.slots[0].target_id_type == "OBJECT"
    scene = bpy.context.scene
    assert (scene.frame_start, scene.frame_end, scene.render.fps) == (1, result.frames, 30)
    assert result.frames == 91  # 3 s at 30 fps, both ends included
    bag = ext_module("addon.blender.action_writer").channelbag_for(lucy_rig)
    curves = list(bag.fcurves)
    assert all(len(c.keyframe_points) == result.frames for c in curves)
    assert curves[0].range()[:] == pytest.approx((1.0, float(result.frames)))
    deform = [b.name for b in lucy_rig.data.bones if b.use_deform]
    if target == "fk":
        # every deform bone's quaternion, plus root/torso/hips location and four switches
        expected = (len(deform) + 2) * 4 + 3 * 3 + 4
    else:
        # the limbs' two bones and their hand or foot are solved by Blender, not keyed;
        # the four IK controls are keyed, and they and the poles carry locations
        expected = (len(deform) + 2 - 12 + 4) * 4 + (3 + 4 + 4) * 3 + 4
    assert len(curves) == expected
    pose, names = _live_heads(bake, ext_module, sim_take, lucy_rig, options, 30)
    _compare(bpy, lucy_rig, pose, names, (1, 17, 45, 90), tolerance=1e-3)
    # no quaternion sign flips between keys: q and -q are one rotation, but keys that
    # jump between them make the curves interpolate the long way round
    quaternions: dict[str, list] = {}
    for curve in curves:
        if curve.data_path.endswith("rotation_quaternion"):
            values = np.empty(2 * result.frames, dtype=np.float32)
            curve.keyframe_points.foreach_get("co", values)
            quaternions.setdefault(curve.data_path, [None] * 4)[curve.array_index] = values[1::2]
    for path, components in quaternions.items():
        q = np.stack(components, axis=1)
        assert (np.sum(q[1:] * q[:-1], axis=1) > 0).all(), path
    stored = json.loads(action["lucy_bake"])
    assert stored["method"] == "tables" and stored["target"] == target
    assert "lucy_tables" in action and "lucy_profile" in action


def test_bvh_take_bakes(bpy, lucy_rig, ext_module, bvh_take):
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target="ik", fps=24)
    result = bake.bake_take(bvh_take, lucy_rig, bpy.context.scene, options)
    assert result.frames == 61 and bpy.context.scene.render.fps == 24
    pose, names = _live_heads(bake, ext_module, bvh_take, lucy_rig, options, 24)
    _compare(bpy, lucy_rig, pose, names, (1, 30, 61), tolerance=1e-3)


def test_naive_method_bakes_too(bpy, lucy_rig, ext_module, sim_take):
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(method="naive", target="fk", fps=30, start_frame=1)
    result = bake.bake_take(sim_take, lucy_rig, bpy.context.scene, options)
    assert json.loads(result.action["lucy_bake"])["method"] == "naive"
    assert "lucy_tables" not in result.action
    pose, names = _live_heads(bake, ext_module, sim_take, lucy_rig, options, 30)
    _compare(bpy, lucy_rig, pose, names, (1, 60), tolerance=1e-3)


def test_rebake_follows_edited_tables(bpy, lucy_rig, ext_module, sim_take):
    bake = ext_module("addon.blender.bake")
    tables_module = ext_module("addon.core.tables")
    first = bake.bake_take(sim_take, lucy_rig, bpy.context.scene, bake.BakeOptions(fps=30))
    tables = tables_module.CorrespondenceTables.from_dict(json.loads(first.action["lucy_tables"]))
    data = tables.to_dict()
    # push every character value of the left hand's sideways table outward
    edited = json.loads(json.dumps(data))
    for row in edited["tables"]["hand.L.x"]:
        row["character"] += 0.3
    edited_tables = tables_module.CorrespondenceTables.from_dict(edited)
    tables_editor = ext_module("addon.blender.tables_editor")
    tables_editor.store_tables(lucy_rig, edited_tables)
    edited_tables = tables_editor.tables_from_armature(lucy_rig)  # as kept: float32 values
    second = bake.bake_take(sim_take, lucy_rig, bpy.context.scene, bake.BakeOptions(fps=30))
    assert json.loads(second.action["lucy_tables"]) == edited_tables.to_dict()
    scene = bpy.context.scene
    scene.frame_set(45)
    moved = np.array(lucy_rig.pose.bones["hand.L"].head)
    lucy_rig.animation_data.action = first.action
    lucy_rig.animation_data.action_slot = first.action.slots[0]
    scene.frame_set(45)
    before = np.array(lucy_rig.pose.bones["hand.L"].head)
    assert np.linalg.norm(moved - before) > 0.01


def test_gaps_are_interpolated_and_reported(bpy, lucy_rig, ext_module, sim_take, tmp_path):
    take = ext_module("common.take")
    original = take.load(sim_take)
    cut = tmp_path / "gappy.take"
    with take.TakeWriter(
        cut, {k: v for k, v in original.header.items() if k not in ("format", "version")}
    ) as writer:
        for i, datagram in enumerate(original.datagrams):
            if not 60 <= i < 90:  # half a second lost
                writer.append_frame(datagram)
    messages = []
    bake = ext_module("addon.blender.bake")
    result = bake.bake_take(
        cut,
        lucy_rig,
        bpy.context.scene,
        bake.BakeOptions(fps=30),
        report=lambda level, text: messages.append((level, text)),
    )
    assert result.resample.gaps and result.frames == 91
    assert any(level == "WARNING" and "gap" in text for level, text in messages)


def test_nla_strip_per_take(bpy, lucy_rig, ext_module, sim_take):
    bake = ext_module("addon.blender.bake")
    result = bake.bake_take(
        sim_take, lucy_rig, bpy.context.scene, bake.BakeOptions(fps=30, nla_strip=True)
    )
    track = lucy_rig.animation_data.nla_tracks[-1]
    strip = track.strips[0]
    assert strip.action == result.action and strip.action_slot == result.action.slots[0]
    assert track.name == sim_take.stem


def test_bad_options_are_refused(bpy, lucy_rig, ext_module, sim_take):
    bake = ext_module("addon.blender.bake")
    with pytest.raises(bake.BakeError, match="expected 'auto' or 'ik' or 'fk'"):
        bake.bake_take(sim_take, lucy_rig, bpy.context.scene, bake.BakeOptions(target="x"))


@pytest.mark.parametrize("target", ["ik", "fk"])
def test_lucy_bake_command_saves_the_live_pose(bpy, ext_module, sim_take, tmp_path, target):
    out = tmp_path / "baked.blend"
    result = run_lucy(
        "bake", str(sim_take), "--out", str(out), "--target", target, "--start-frame", "1"
    )
    assert result.returncode == 0, result.stderr[-3000:] + result.stdout[-2000:]
    assert "baked 91 frames" in result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    rig = bpy.data.objects["Lucy"]
    action = rig.animation_data.action
    assert action.name == "calisthenics" and rig.animation_data.action_slot == action.slots[0]
    assert (bpy.context.scene.frame_start, bpy.context.scene.frame_end) == (1, 91)
    assert tuple(action.frame_range) == (1.0, 91.0)
    # the saved action, evaluated after reopening, is the pose live driving would give
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target=target, fps=30)
    pose, names = _live_heads(bake, ext_module, sim_take, rig, options, 30)
    _compare(bpy, rig, pose, names, (1, 33, 91), tolerance=1e-3)


KEY_PROPERTIES = ("co", "handle_left", "handle_right", "interpolation", "handle_left_type")


def _every_key(bpy, ext_module, arm) -> dict:
    """(data_path, index, property) -> the values of every key of ``arm``'s action."""
    bag = ext_module("addon.blender.action_writer").channelbag_for(arm)
    out = {}
    for curve in bag.fcurves:
        points = curve.keyframe_points
        for name in KEY_PROPERTIES:
            width = 2 if name in ("co", "handle_left", "handle_right") else 1
            values = np.empty(width * len(points), np.float32 if width == 2 else np.int32)
            points.foreach_get(name, values)
            out[curve.data_path, curve.array_index, name] = values
    return out


def test_saving_a_bake_writes_the_whole_file_through_the_public_operator(
    bpy, lucy_rig, ext_module, sim_take, tmp_path
):
    """The save is Blender's own ``wm.save_as_mainfile`` (no private module: issue 24): the
    open file becomes the saved one, and the file holds the interface and the active scene
    as well as the data (what ``bpy.data.libraries.write``, the other public writer, drops).
    Its cost: the view layer is evaluated around the operator (docs/bench-bake.md)."""
    bake, commands = ext_module("addon.blender.bake"), ext_module("addon.commands")
    options = bake.BakeOptions(target="fk", fps=30)
    bake.bake_take(sim_take, lucy_rig, bpy.context.scene, options, report=lambda *_: None)
    active = bpy.context.scene.name
    scenes = {active, bpy.data.scenes.new("Another").name}  # first by name: not the active
    out = tmp_path / "baked.blend"
    commands.save_blend(out)
    assert bpy.data.filepath == str(out)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(out), load_ui=True)
    assert {s.name for s in bpy.data.scenes} == scenes
    assert bpy.context.scene.name == active
    assert len(bpy.data.screens) > 0 and len(bpy.data.workspaces) > 0
    assert bpy.data.objects["Lucy"].animation_data.action.name == "calisthenics"


def test_the_saved_bake_reopens_with_every_key(bpy, lucy_rig, ext_module, sim_take, tmp_path):
    """``lucy bake``'s file, opened in another process, holds the action assigned with
    its slot and exactly the keys a bake in this process makes."""
    out = tmp_path / "baked.blend"
    result = run_lucy("bake", str(sim_take), "--out", str(out), "--target", "fk", "--fps", "30")
    assert result.returncode == 0, result.stderr[-3000:] + result.stdout[-2000:]
    bake = ext_module("addon.blender.bake")
    options = bake.BakeOptions(target="fk", fps=30)
    bake.bake_take(sim_take, lucy_rig, bpy.context.scene, options, report=lambda *_: None)
    expected = _every_key(bpy, ext_module, lucy_rig)
    bpy.ops.wm.open_mainfile(filepath=str(out))
    rig = bpy.data.objects["Lucy"]
    action = rig.animation_data.action
    assert action.name == "calisthenics" and rig.animation_data.action_slot == action.slots[0]
    got = _every_key(bpy, ext_module, rig)
    assert got.keys() == expected.keys() and len(got) > 100 * len(KEY_PROPERTIES)
    for key, values in expected.items():
        assert np.array_equal(got[key], values), key


def test_a_take_recorded_before_wire_v2_bakes_to_the_same_keys(
    bpy, lucy_rig, ext_module, sim_take, tmp_path
):
    """The sim take again with every frame as a v1 datagram (repacked by hand from the
    v1 table): ``lucy bake`` keys it exactly as this process bakes the v2 original."""
    take = ext_module("common.take")
    original = take.load(sim_take)
    path = tmp_path / "calisthenics.take"
    header = {k: v for k, v in original.header.items() if k not in ("format", "version")}
    with take.TakeWriter(path, {**header, "wire_version": 1}) as writer:
        for datagram in original.datagrams:
            writer.append_frame(v1_from_v2(datagram))
    assert {d[4] for d in take.load(path).datagrams} == {1}
    out = tmp_path / "baked.blend"
    result = run_lucy("bake", str(path), "--out", str(out), "--target", "fk", "--fps", "30")
    assert result.returncode == 0, result.stderr[-3000:] + result.stdout[-2000:]
    assert "baked 91 frames" in result.stdout
    bake = ext_module("addon.blender.bake")
    # the v1 take has no timecode (keys from 1); the v2 one, from 1 as well
    options = bake.BakeOptions(target="fk", fps=30, start_frame=1)
    bake.bake_take(sim_take, lucy_rig, bpy.context.scene, options, report=lambda *_: None)
    expected = _every_key(bpy, ext_module, lucy_rig)
    bpy.ops.wm.open_mainfile(filepath=str(out))
    got = _every_key(bpy, ext_module, bpy.data.objects["Lucy"])
    assert got.keys() == expected.keys() and len(got) > 100 * len(KEY_PROPERTIES)
    for key, values in expected.items():
        assert np.array_equal(got[key], values), key


def _all_lost_take(ext_module, sim_take, path):
    take, wire = ext_module("common.take"), ext_module("common.wire")
    original = take.load(sim_take)
    with take.TakeWriter(
        path, {k: v for k, v in original.header.items() if k not in ("format", "version")}
    ) as writer:
        for frame in original.frames:
            frame.status[:] = wire.STATUS_LOST  # the devices never delivered
            writer.append_frame(wire.encode(frame))
    return path


def test_a_take_with_no_valid_samples_is_refused(bpy, lucy_rig, ext_module, sim_take, tmp_path):
    path = _all_lost_take(ext_module, sim_take, tmp_path / "lost.take")
    bake = ext_module("addon.blender.bake")
    with pytest.raises(bake.BakeError, match=r"no valid samples: every point of all \d+ frames"):
        bake.bake_take(path, lucy_rig, bpy.context.scene, bake.BakeOptions(fps=30))


def test_lucy_bake_of_a_take_with_no_valid_samples_exits_2(ext_module, sim_take, tmp_path):
    path = _all_lost_take(ext_module, sim_take, tmp_path / "lost.take")
    out = tmp_path / "o.blend"
    result = run_lucy("bake", str(path), "--out", str(out))
    assert result.returncode == 2 and "no valid samples" in result.stderr
    assert not out.exists()


def test_lucy_bake_names_a_missing_take(tmp_path):
    result = run_lucy("bake", str(tmp_path / "none.take"), "--out", str(tmp_path / "o.blend"))
    assert result.returncode == 2 and "no such take file" in result.stderr


def test_bake_operator_reports_and_is_undoable(bpy, lucy_rig, sim_take):
    assert "UNDO" in bpy.types.LUCY_OT_bake_take.bl_options
    result = bpy.ops.lucy.bake_take(filepath=str(sim_take), target="fk", fps=25)
    assert result == {"FINISHED"}
    assert lucy_rig.animation_data.action.name == "calisthenics"
    assert bpy.context.scene.render.fps == 25


def test_bake_operator_cancels_on_a_bad_take(bpy, lucy_rig, tmp_path):
    bad = tmp_path / "bad.take"
    bad.write_bytes(b"not a take at all")
    # an operator that reports an error raises it to a script caller, with the message
    with pytest.raises(RuntimeError, match="expected b'LUCYTAKE'"):
        bpy.ops.lucy.bake_take(filepath=str(bad))
    assert lucy_rig.animation_data.action is None  # nothing was half-written


@pytest.fixture(scope="module")
def studio_take(tmp_path_factory):
    """A take of the embedded emulated studio: Flock of Birds on a pty, a strain-gauge
    ADC board and a FreeD camera over UDP, recorded by the bridge in real time."""
    folder = tmp_path_factory.mktemp("takes")
    path = folder / "studio.take"
    config = private_emulated_studio(folder)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "lucy_live.bridge",
            "record",
            "--config",
            str(config),
            "--emulate",
            "--out",
            str(path),
            "--seconds",
            "2",
            "--quiet-network",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr + result.stdout
    return path


def test_studio_take_bakes_body_and_camera(bpy, lucy_rig, ext_module, studio_take, tmp_path):
    bake = ext_module("addon.blender.bake")
    profile_module = ext_module("addon.core.profile")
    performers = ext_module("bridge.performers")
    # A hardware take carries no skeleton-derived calibration: it needs a saved profile.
    with pytest.raises(bake.BakeError, match="--profile"):
        bake.bake_take(studio_take, lucy_rig, bpy.context.scene, bake.BakeOptions())
    calibration = performers.open_performer("sim://calisthenics?height=1.70&seed=1").calibration()
    profile_path = tmp_path / "performer.json"
    profile_module.PerformerProfile.from_dict(calibration).save(profile_path)
    profile = profile_module.PerformerProfile.load(profile_path)
    result = bake.bake_take(
        studio_take,
        lucy_rig,
        bpy.context.scene,
        bake.BakeOptions(fps=30, profile=profile, start_frame=1),
    )
    assert result.camera_action is not None
    camera = bpy.data.objects["Studio camera"]
    assert camera.animation_data.action_slot is not None
    assert bpy.context.scene.camera == camera
    lens = ext_module("addon.core.lens").LensCalibration()
    bpy.context.scene.frame_set(10)
    assert lens.focal_length_mm(0x555) <= camera.data.lens <= lens.focal_length_mm(0xFFF)
    # the keying render keeps the tracked studio camera instead of framing its own
    ext_module("addon.blender.render_setup").setup_render(bpy.context.scene)
    assert bpy.context.scene.camera == camera


# -- keys at the take's timecode ------------------------------------------------------------


def record_at_timecode(out, rate: str, start: str) -> None:
    """A 2 s clap take recorded by the bridge's own command, its timecode free-running
    from ``start`` at ``rate``."""
    argv = [sys.executable, "-m", "lucy_live.bridge", "record"]
    argv += ["--source", "sim://clap?seed=5&speed=max", "--seconds", "2", "--quiet-network"]
    argv += ["--timecode-rate", rate, "--timecode-start", start, "--out", str(out)]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr + result.stdout


@pytest.fixture(scope="module")
def tc_takes(tmp_path_factory):
    """Takes at 25 from 10:00:00:00, at 29.97 drop-frame from 01:00:00;00, at 25 from
    20:00:00:00 (past Blender's last frame)."""
    folder = tmp_path_factory.mktemp("tc")
    takes = {
        "ten": (folder / "ten.take", "25", "10:00:00:00"),
        "df": (folder / "df.take", "29.97df", "01:00:00;00"),
        "late": (folder / "late.take", "25", "20:00:00:00"),
    }
    for path, rate, start in takes.values():
        record_at_timecode(path, rate, start)
    return {name: path for name, (path, _, _) in takes.items()}


def _key_frames(ext_module, arm) -> np.ndarray:
    """The frames of every key of every curve of ``arm``'s action, (curves, keys)."""
    bag = ext_module("addon.blender.action_writer").channelbag_for(arm)
    out = []
    for curve in bag.fcurves:
        co = np.empty(2 * len(curve.keyframe_points), np.float32)
        curve.keyframe_points.foreach_get("co", co)
        out.append(co[0::2])
    return np.array(out)


def test_a_take_keys_at_its_timecode_frames(bpy, lucy_rig, ext_module, tc_takes):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    options = bake.BakeOptions(target="fk", nla_strip=True)  # no fps: the timecode's
    result = bake.bake_take(tc_takes["ten"], lucy_rig, scene, options, report=lambda *_: None)
    first = 10 * 3600 * 25
    assert (
        result.first_frame == first and result.fps == 25 and str(result.timecode) == ("10:00:00:00")
    )
    frames = _key_frames(ext_module, lucy_rig)
    assert result.frames > 40 and frames.shape[1] == result.frames
    assert (frames == np.arange(first, first + result.frames)).all()
    assert (scene.render.fps, scene.render.fps_base) == (25, 1.0)
    assert (scene.frame_start, scene.frame_end) == (first, first + result.frames - 1)
    assert tuple(result.action.frame_range) == (first, first + result.frames - 1)
    stored = json.loads(result.action["lucy_bake"])
    assert stored["timecode_start"] == "10:00:00:00" and stored["timecode_rate"] == "25"
    assert stored["start_frame"] == first and stored["fps"] == 25
    strip = lucy_rig.animation_data.nla_tracks[-1].strips[0]
    assert strip.frame_start == first


def test_start_frame_overrides_the_timecode(bpy, lucy_rig, ext_module, tc_takes):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    options = bake.BakeOptions(target="fk", start_frame=1)
    result = bake.bake_take(tc_takes["ten"], lucy_rig, scene, options, report=lambda *_: None)
    frames = _key_frames(ext_module, lucy_rig)
    assert (frames == np.arange(1, result.frames + 1)).all()
    assert (scene.frame_start, scene.frame_end, scene.render.fps) == (1, result.frames, 25)
    stored = json.loads(result.action["lucy_bake"])
    assert stored["start_frame"] == 1 and stored["timecode_start"] == "10:00:00:00"


def test_a_drop_frame_take_keys_at_its_frame_count(bpy, lucy_rig, ext_module, tc_takes):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    options = bake.BakeOptions(target="fk")
    result = bake.bake_take(tc_takes["df"], lucy_rig, scene, options, report=lambda *_: None)
    # 01:00:00;00 at 29.97 DF: 3600 * 30 labels less 2 for each of 54 minutes
    assert result.first_frame == 107892 == 3600 * 30 - 2 * 54
    frames = _key_frames(ext_module, lucy_rig)
    assert (frames == np.arange(107892, 107892 + result.frames)).all()
    assert scene.render.fps == 30 and scene.render.fps_base == pytest.approx(1.001)
    assert scene.frame_start == 107892
    stored = json.loads(result.action["lucy_bake"])
    assert stored["timecode_start"] == "01:00:00;00" and stored["timecode_rate"] == "29.97df"


def test_a_take_past_blenders_last_frame_keys_from_1_with_a_warning(
    bpy, lucy_rig, ext_module, tc_takes
):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    assert bpy.types.Scene.bl_rna.properties["frame_end"].hard_max == bake.MAXFRAME
    messages = []
    options = bake.BakeOptions(target="fk")
    result = bake.bake_take(
        tc_takes["late"], lucy_rig, scene, options, report=lambda *m: messages.append(m)
    )
    assert result.first_frame == 1 and _key_frames(ext_module, lucy_rig)[0][0] == 1
    (warning,) = [text for level, text in messages if level == "WARNING"]
    assert "late.take" in warning and "20:00:00:00" in warning
    assert "1048574" in warning and "--start-frame" in warning and "frame 1" in warning
    assert f"to {20 * 3600 * 25 + 50}" in warning  # 2 s at 25: 51 frames
    assert json.loads(result.action["lucy_bake"])["timecode_start"] == "20:00:00:00"
    # A start frame given by hand that cannot hold the take is refused.
    too_late = bake.BakeOptions(target="fk", start_frame=bake.MAXFRAME - 10)
    with pytest.raises(bake.BakeError, match=f"of at most {bake.MAXFRAME - 50}"):
        bake.bake_take(tc_takes["late"], lucy_rig, scene, too_late, report=lambda *_: None)


def test_a_v1_take_still_keys_from_frame_1(bpy, lucy_rig, ext_module, tc_takes, tmp_path):
    take = ext_module("common.take")
    original = take.load(tc_takes["ten"])
    path = tmp_path / "v1.take"
    header = {k: v for k, v in original.header.items() if k not in ("format", "version")}
    header.pop("timecode", None)
    with take.TakeWriter(path, {**header, "wire_version": 1}) as writer:
        for datagram in original.datagrams:
            writer.append_frame(v1_from_v2(datagram))
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    result = bake.bake_take(path, lucy_rig, scene, bake.BakeOptions(target="fk"))
    assert result.timecode is None and result.first_frame == 1 and result.fps == 24
    frames = _key_frames(ext_module, lucy_rig)
    assert (frames == np.arange(1, result.frames + 1)).all()
    stored = json.loads(result.action["lucy_bake"])
    assert stored["timecode_start"] is None and stored["start_frame"] == 1


def test_lucy_bake_keys_at_the_timecode(bpy, tc_takes, tmp_path):
    out = tmp_path / "tc.blend"
    result = run_lucy("bake", str(tc_takes["ten"]), "--out", str(out), "--target", "fk")
    assert result.returncode == 0, result.stderr[-3000:] + result.stdout[-2000:]
    assert "at 25 fps from frame 900000 (timecode 10:00:00:00)" in result.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    scene = bpy.context.scene
    assert scene.frame_start == 900000 and scene.render.fps == 25
    action = bpy.data.objects["Lucy"].animation_data.action
    assert action.frame_range[0] == 900000


def test_bake_operator_keys_at_the_timecode_or_from_start_frame(bpy, lucy_rig, tc_takes):
    scene = bpy.context.scene
    assert bpy.ops.lucy.bake_take(filepath=str(tc_takes["ten"]), target="fk") == {"FINISHED"}
    assert (scene.frame_start, scene.render.fps) == (900000, 25)
    result = bpy.ops.lucy.bake_take(
        filepath=str(tc_takes["ten"]), target="fk", at_timecode=False, start_frame=5
    )
    assert result == {"FINISHED"} and scene.frame_start == 5
    assert lucy_rig.animation_data.action.frame_range[0] == 5
