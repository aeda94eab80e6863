"""One studio-camera driver: the live tick's one frame is the bake's frame."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender


def test_one_frame_is_the_takes_frame(ext_module):
    studio = ext_module("addon.blender.studio_camera")
    lens_module = ext_module("addon.core.lens")
    live = ext_module("addon.live")
    lens = lens_module.LensCalibration(mount_offset_m=(0.0, 0.1, 0.2))
    driver = studio.StudioCameraDriver(lens)
    columns = np.array([[30.0, -10.0, 2.0, 1.0, -4.0, 1.5, 20000.0, 40000.0]])
    location, rotation, focal, focus = driver.channels(columns)
    state = live.LiveCamera(
        camera_id=1,
        status=0,
        pan=30.0,
        tilt=-10.0,
        roll=2.0,
        position=(1.0, -4.0, 1.5),
        zoom=20000.0,
        focus=40000.0,
        user=0,
        pose_time_ns=0,
        lens_time_ns=0,
    )
    frame = driver.frame(state)
    np.testing.assert_allclose(frame.location, location[0], atol=1e-9)
    assert abs(np.dot(frame.rotation, rotation[0])) == pytest.approx(1.0, abs=1e-9)
    assert frame.focal_length_mm == pytest.approx(float(focal[0]))
    assert frame.focus_distance_m == pytest.approx(float(focus[0]))


def test_set_up_and_apply_drive_the_blender_camera(bpy, empty_scene, ext_module):
    studio = ext_module("addon.blender.studio_camera")
    lens = ext_module("addon.core.lens").LensCalibration(sensor_width_mm=24.0)
    driver = studio.StudioCameraDriver(lens)
    camera = studio.studio_camera(empty_scene)
    driver.set_up(empty_scene, camera)
    assert empty_scene.camera == camera
    assert camera.data.sensor_fit == "HORIZONTAL" and camera.data.sensor_width == 24.0
    assert camera.data.dof.use_dof
    frame = studio.CameraFrame((1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0), 35.0, 4.5)
    driver.apply(camera, frame)
    assert tuple(camera.location) == (1.0, 2.0, 3.0)
    assert camera.data.lens == pytest.approx(35.0)
    assert camera.data.dof.focus_distance == pytest.approx(4.5)
