"""Bake the studio camera's FreeD tracking into a Blender camera action.

One action, two slots: the camera object (location, rotation_quaternion) and its camera
data (lens in mm, depth-of-field focus distance in m), both from the take's FreeD data
through the lens calibration (:class:`.studio_camera.StudioCameraDriver`, the driver the
live tick moves the camera with).
"""

from __future__ import annotations

import bpy
import numpy as np

from ..core.lens import LensCalibration
from . import action_writer as aw
from .studio_camera import StudioCameraDriver, studio_camera


def bake_camera(
    scene: bpy.types.Scene,
    frames: np.ndarray,
    camera_columns: np.ndarray,
    lens: LensCalibration,
    action_name: str,
) -> bpy.types.Action:
    """Write the camera action for ``frames`` (scene frame numbers) from ``camera_columns``
    (N, 8: pan, tilt, roll degrees, x, y, z m, zoom, focus counts), assign it, and make
    the studio camera the scene's camera."""
    driver = StudioCameraDriver(lens)
    camera = studio_camera(scene)
    data = camera.data
    driver.set_up(scene, camera)
    location, rotation, focal_length, focus = driver.channels(camera_columns)
    action, object_slot, object_bag = aw.new_slotted_action(action_name, camera)
    aw.write_channels(
        object_bag,
        [aw.Channel("location", i, "Transform") for i in range(3)]
        + [aw.Channel("rotation_quaternion", i, "Transform") for i in range(4)],
        frames,
        np.concatenate([location, rotation], axis=1),
    )
    aw.assign_action(camera, action, object_slot)
    data_slot = action.slots.new(id_type="CAMERA", name=data.name)
    data_bag = action.layers[0].strips[0].channelbag(data_slot, ensure=True)
    aw.write_channels(
        data_bag,
        [aw.Channel("lens", 0, "Lens"), aw.Channel("dof.focus_distance", 0, "Lens")],
        frames,
        np.stack([focal_length, focus], axis=1),
    )
    aw.assign_action(data, action, data_slot)
    action["lucy_lens_calibration"] = lens.to_json()
    return action
