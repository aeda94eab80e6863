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
