"""The studio camera baked from FreeD columns through the lens tables."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender


def test_camera_action_has_object_and_data_slots(bpy, empty_scene, ext_module):
    camera_bake = ext_module("addon.blender.camera_bake")
    lens_module = ext_module("addon.core.lens")
    quat = ext_module("common.rotation_arrays")
    count = 90
    t = np.arange(count) / 30.0
    columns = np.stack(
        [
            20 * np.sin(t),
            -5 + t,
            np.zeros(count),
            np.full(count, 1.0),
            -4 + 0.1 * t,
            np.full(count, 1.5),
            np.linspace(0, 0xFFFF, count),
            np.linspace(0xFFFF, 0, count),
        ],
        axis=1,
    )
    lens = lens_module.LensCalibration()
    frames = np.arange(1, count + 1, dtype=float)
    action = camera_bake.bake_camera(empty_scene, frames, columns, lens, "Take camera")
    camera = bpy.data.objects[ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME]
    assert camera.animation_data.action == action
    assert camera.animation_data.action_slot == action.slots[0]
    assert camera.data.animation_data.action_slot == action.slots[1]
    assert {s.target_id_type for s in action.slots} == {"OBJECT", "CAMERA"}
    for frame in (1, 45, 90):
        empty_scene.frame_set(frame)
        row = columns[frame - 1]
        assert camera.data.lens == pytest.approx(float(lens.focal_length_mm(row[6])), rel=1e-5)
        assert camera.data.dof.focus_distance == pytest.approx(
            float(lens.focus_distance_m(row[7])), rel=1e-4
        )
        assert np.allclose(camera.location, row[3:6], atol=1e-6)
        expected = lens_module.freed_camera_orientation([row[0]], [row[1]], [row[2]])[0]
        got = np.array(camera.rotation_quaternion)
        assert abs(np.dot(got, expected)) == pytest.approx(1.0, abs=1e-6)
        view = quat.rotate(got, np.array([0.0, 0.0, -1.0]))
        pan = np.degrees(np.arctan2(view[0], view[1]))
        assert pan == pytest.approx(row[0], abs=1e-3)
    assert "lucy_lens_calibration" in action


# -- the camera at the take's timecode ------------------------------------------------------


def _record_with_camera(ext_module, folder, rate: str, start: str):
    """A 2 s clap take recorded by the bridge's own command at ``rate`` from ``start``
    (free-run), then written again with a FreeD camera in every frame (panning a degree a
    frame, zoom and focus counting up): a body, a camera and a timecode in each frame."""
    import subprocess
    import sys

    take, wire = ext_module("common.take"), ext_module("common.wire")
    body = folder / f"body-{rate}.take"
    argv = [sys.executable, "-m", "lucy_live.bridge", "record", "--quiet-network"]
    argv += ["--source", "sim://clap?seed=5&speed=max", "--seconds", "2"]
    argv += ["--timecode-rate", rate, "--timecode-start", start, "--out", str(body)]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr + result.stdout
    original = take.load(body)
    path = folder / f"camera-{rate}.take"
    header = {k: v for k, v in original.header.items() if k not in ("format", "version")}
    with take.TakeWriter(path, header) as writer:
        for k, frame in enumerate(original.frames):
            frame.camera = wire.CameraState(
                pan=float(k), tilt=-10.0, position=(0.0, -4.0, 1.5), zoom=0x555 + k, focus=k
            )
            writer.append_frame(wire.encode(frame))
    return path


@pytest.fixture(scope="module")
def camera_takes(tmp_path_factory, ext_module):
    folder = tmp_path_factory.mktemp("camera-tc")
    return {
        "25": _record_with_camera(ext_module, folder, "25", "10:00:00:00"),
        "29.97df": _record_with_camera(ext_module, folder, "29.97df", "00:09:59;29"),
    }


def _keyed_frames(ext_module, target) -> list[np.ndarray]:
    """The frames of the keys of each curve of ``target``'s assigned action slot."""
    bag = ext_module("addon.blender.action_writer").channelbag_for(target)
    assert bag is not None and len(bag.fcurves), f"{target.name}: no keyed curves"
    out = []
    for curve in bag.fcurves:
        co = np.empty(2 * len(curve.keyframe_points), np.float32)
        curve.keyframe_points.foreach_get("co", co)
        out.append(co[0::2])
    return out


@pytest.mark.parametrize(
    ("rate", "first"),
    [("25", 10 * 3600 * 25), ("29.97df", 10 * 60 * 30 - 2 * 9 - 1)],  # 00:09:59;29
)
def test_the_camera_keys_at_the_bodys_timecode_frames(
    bpy, lucy_rig, ext_module, camera_takes, rate, first
):
    """Frame N of the scene is timecode N for the camera as for the body: the camera's
    object and lens curves key exactly the body's frames, from the take's first timecode
    frame, and the pan keyed at frame first + k is the take's k-th frame's."""
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    options = bake.BakeOptions(target="fk")
    result = bake.bake_take(camera_takes[rate], lucy_rig, scene, options, report=lambda *_: None)
    assert result.camera_action is not None and result.first_frame == first
    expected = np.arange(first, first + result.frames)
    body = _keyed_frames(ext_module, lucy_rig)
    camera = bpy.data.objects[ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME]
    for curves in (body, _keyed_frames(ext_module, camera), _keyed_frames(ext_module, camera.data)):
        for frames in curves:
            assert (frames == expected).all(), (frames[:3], expected[:3])
    assert (scene.frame_start, scene.frame_end) == (first, first + result.frames - 1)
    # The take's clip in its OpenTimelineIO timeline (lucy takes --otio) covers the keys.
    take_list = ext_module("addon.take_list")
    timeline = ext_module("addon.timeline_export").build_timeline(
        [take_list.read_take_info(camera_takes[rate])]
    )
    (clip,) = timeline.tracks[0].find_clips()
    assert clip.source_range.start_time.value == first == timeline.global_start_time.value
    assert clip.source_range.duration.value == result.frames
    # The lens at frame first + k is the take's at capture time k / fps: at a key whose
    # instant is a frame of the take (60 Hz), that frame's zoom (0x555 + its index).
    lens = ext_module("addon.core.lens").LensCalibration()
    times_s = ext_module("addon.take_io").load_take(camera_takes[rate]).times_s
    checked = []
    for k in range(0, result.frames, 5):
        same = np.flatnonzero(np.abs(times_s - k / result.fps) < 1e-6)
        if not len(same):
            continue
        scene.frame_set(first + k)
        at = int(same[0])
        zoom = float(lens.focal_length_mm(0x555 + at))
        assert camera.data.lens == pytest.approx(zoom, rel=1e-4), (k, at)
        checked.append(k)
    assert checked[0] == 0 and (rate != "25" or len(checked) == len(range(0, result.frames, 5)))


def test_start_frame_moves_the_camera_with_the_body(bpy, lucy_rig, ext_module, camera_takes):
    bake = ext_module("addon.blender.bake")
    scene = bpy.context.scene
    options = bake.BakeOptions(target="fk", start_frame=7)
    result = bake.bake_take(camera_takes["25"], lucy_rig, scene, options, report=lambda *_: None)
    expected = np.arange(7, 7 + result.frames)
    camera = bpy.data.objects[ext_module("addon.blender.studio_camera").STUDIO_CAMERA_NAME]
    keyed = _keyed_frames(ext_module, lucy_rig) + _keyed_frames(ext_module, camera)
    keyed += _keyed_frames(ext_module, camera.data)
    assert all((frames == expected).all() for frames in keyed)
    assert (scene.frame_start, scene.frame_end) == (7, 6 + result.frames)
