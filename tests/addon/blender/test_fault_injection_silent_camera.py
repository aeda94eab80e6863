"""The studio camera is never driven or keyed from no data: a FreeD camera that has not
spoken yet (the bridge sends its state as zeros with status lost) leaves the scene's own
camera live and in the bake; a take holding only the camera's data bakes the camera.

The takes are the bridge's own recordings (`lucy-bridge record`), the body's rewritten
with a camera state in every frame, the first ones lost, as the bridge sends them before
the camera's first packet."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.blender

SILENT_FRAMES = 40  # the camera's first frames: not spoken yet


def _bridge_record(folder, url: str, name: str, seconds: str = "2"):
    path = folder / name
    argv = [sys.executable, "-m", "lucy_live.bridge", "record", "--quiet-network"]
    argv += ["--source", url, "--seconds", seconds, "--timecode-rate", "25"]
    argv += ["--timecode-start", "10:00:00:00", "--out", str(path)]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr + result.stdout
    return path


def _with_camera(ext_module, body, path, silent: int):
    """``body`` again with a camera in every frame: lost and zero for the first
    ``silent`` frames, then panning a degree a frame from 30 degrees at (1, -4, 1.5) m."""
    take, wire = ext_module("common.take"), ext_module("common.wire")
    original = take.load(body)
    header = {k: v for k, v in original.header.items() if k not in ("format", "version")}
    with take.TakeWriter(path, header) as writer:
        for k, frame in enumerate(original.frames):
            if k < silent:
                frame.camera = wire.CameraState(status=wire.STATUS_LOST)
            else:
                frame.camera = wire.CameraState(
                    pan=30.0 + k, tilt=-10.0, position=(1.0, -4.0, 1.5), zoom=0x555 + k, focus=k
                )
            writer.append_frame(wire.encode(frame))
    return path


@pytest.fixture(scope="module")
def takes(tmp_path_factory, ext_module):
    folder = tmp_path_factory.mktemp("silent-camera")
    body = _bridge_record(folder, "sim://clap?seed=5&speed=max", "body.take")
    return {
        "late": _with_camera(ext_module, body, folder / "late.take", SILENT_FRAMES),
        "mute": _with_camera(ext_module, body, folder / "mute.take", 10**9),
        "camera": _bridge_record(folder, "sim://camera?seed=1&speed=max", "camera.take"),
    }


def _user_camera(bpy, scene):
    data = bpy.data.cameras.new("My camera")
    camera = bpy.data.objects.new("My camera", data)
    scene.collection.objects.link(camera)
    camera.location = (3.0, -7.0, 2.0)
    scene.camera = camera
    return camera


def _keys(ext_module, target) -> dict[str, np.ndarray]:
    """data path[index] -> (K, 2) keyed (frame, value) of ``target``'s slot."""
    bag = ext_module("addon.blender.action_writer").channelbag_for(target)
    out = {}
    for curve in bag.fcurves:
        co = np.empty(2 * len(curve.keyframe_points), np.float32)
        curve.keyframe_points.foreach_get("co", co)
        out[f"{curve.data_path}[{curve.array_index}]"] = co.reshape(-1, 2)
    return out


def test_the_bake_keys_the_camera_only_from_its_first_data(bpy, lucy_rig, ext_module, takes):
    bake = ext_module("addon.blender.bake")
    take_io = ext_module("addon.take_io")
    lens = ext_module("addon.core.lens").LensCalibration()
    scene = bpy.context.scene
    result = bake.bake_take(takes["late"], lucy_rig, scene, bake.BakeOptions(target="fk"))
    camera = bpy.data.objects[ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME]
    arrays = take_io.load_take(takes["late"])
    spoke_s = arrays.times_s[SILENT_FRAMES]  # the camera's first data, from the first frame
    first_keyed = result.first_frame + int(np.ceil(spoke_s * result.fps - 1e-6))
    object_keys, lens_keys = _keys(ext_module, camera), _keys(ext_module, camera.data)
    for keys in (*object_keys.values(), *lens_keys.values()):
        assert keys[0, 0] == first_keyed and keys[-1, 0] == result.first_frame + result.frames - 1
    # Never the origin and the lens of zoom 0 (8.5 mm): the data's position and lens.
    assert np.allclose(object_keys["location[0]"][:, 1], 1.0)
    assert np.allclose(object_keys["location[1]"][:, 1], -4.0, atol=0.5)
    assert (
        lens_keys["lens[0]"][:, 1].min()
        >= float(lens.focal_length_mm(0x555 + SILENT_FRAMES)) - 1e-3
    )
    # The body is keyed from the first frame as before.
    body = _keys(ext_module, lucy_rig)
    assert all(keys[0, 0] == result.first_frame for keys in body.values())


def test_a_camera_that_never_spoke_is_not_keyed_and_the_scene_keeps_its_camera(
    bpy, lucy_rig, ext_module, takes
):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    mine = _user_camera(bpy, scene)
    said = []
    result = bake.bake_take(
        takes["mute"],
        lucy_rig,
        scene,
        bake.BakeOptions(target="fk"),
        report=lambda *a: said.append(a),
    )
    assert result.camera_action is None and result.action is not None
    assert scene.camera == mine and tuple(mine.location) == (3.0, -7.0, 2.0)
    name = ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME
    assert bpy.data.objects.get(name) is None
    assert any(level == "WARNING" and "never had data" in text for level, text in said)


def test_a_take_of_the_camera_alone_bakes_the_camera(bpy, ext_module, takes, tmp_path):
    """`lucy bake` of a take from a studio with only the FreeD camera used to stop at "no
    valid samples"."""
    commands = ext_module("addon.commands")
    said = []
    out = tmp_path / "camera.blend"
    (result,) = commands.bake_file(takes["camera"], out, report=lambda *a: said.append(a))
    assert out.is_file() and result.action is None and result.camera_action is not None
    scene = bpy.context.scene
    camera = bpy.data.objects[ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME]
    assert scene.camera == camera
    first = 10 * 3600 * 25  # 10:00:00:00 at 25 fps
    assert result.first_frame == first and result.fps == 25
    for keys in (*_keys(ext_module, camera).values(), *_keys(ext_module, camera.data).values()):
        assert keys[0, 0] == first and keys[-1, 0] == first + result.frames - 1
    assert (scene.frame_start, scene.frame_end) == (first, first + result.frames - 1)
    rig = next(o for o in scene.objects if o.type == "ARMATURE")
    assert rig.animation_data is None or rig.animation_data.action is None
    assert any("studio camera only" in text for _level, text in said)


def test_the_live_camera_waits_for_data_and_holds_through_a_loss(bpy, empty_scene, ext_module):
    live_camera = ext_module("addon.blender.live_camera")
    sample = ext_module("addon.live.sample")
    wire = ext_module("common.wire")
    lens = ext_module("addon.core.lens").LensCalibration()
    scene = empty_scene
    mine = _user_camera(bpy, scene)

    def state(status, pan=0.0, position=(0.0, 0.0, 0.0), zoom=0.0):
        return sample.LiveCamera(0, status, pan, -5.0, 0.0, position, zoom, 0.0, 0, 0, 0)

    driver = live_camera.LiveStudioCamera(lens)
    silent = state(wire.STATUS_LOST)
    driver.drive(scene, silent, silent)  # the bridge's camera before its first packet
    assert scene.camera == mine and bpy.data.objects.get(driver.camera_name) is None
    spoke = state(wire.STATUS_OK, pan=20.0, position=(1.0, -4.0, 1.5), zoom=0x800)
    driver.drive(scene, spoke, silent)  # a lens state without data takes the pose's
    studio = bpy.data.objects[driver.camera_name]
    assert scene.camera == studio and tuple(studio.location) == pytest.approx(
        (1.0, -4.0, 1.5), abs=0.3
    )
    assert studio.data.lens == pytest.approx(float(lens.focal_length_mm(0x800)), rel=1e-4)
    shown = (tuple(studio.location), studio.data.lens)
    driver.drive(scene, silent, silent)  # lost again: the last pose shown is held
    assert (tuple(studio.location), studio.data.lens) == shown and scene.camera == studio
