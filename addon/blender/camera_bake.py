"""Bake the studio camera's FreeD tracking into a Blender camera action.

One action, two slots: the camera object (location, rotation_quaternion) and its camera
data (lens in mm, depth-of-field focus distance in m), both from the take's FreeD data
through the lens tables.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..core.lens import LensCalibration, freed_camera_orientation
from ..core.pose_space import continuous_quaternions
from . import action_writer as aw

STUDIO_CAMERA_NAME = "Studio camera"


def studio_camera(scene: bpy.types.Scene) -> bpy.types.Object:
    """The scene's studio camera object (created on first use), quaternion rotation."""
    camera = bpy.data.objects.get(STUDIO_CAMERA_NAME)
    if camera is None:
        data = bpy.data.cameras.new(STUDIO_CAMERA_NAME)
        camera = bpy.data.objects.new(STUDIO_CAMERA_NAME, data)
        scene.collection.objects.link(camera)
    camera.rotation_mode = "QUATERNION"
    return camera


def camera_channels(
    camera_columns: np.ndarray, lens: LensCalibration
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(location (N, 3) m, rotation (N, 4) (w, x, y, z), lens (N,) mm, focus (N,) m)
    from camera columns pan, tilt, roll (degrees), x, y, z (m), zoom, focus (counts). The
    location is the lens's entrance pupil: the FreeD position plus the mount offset and
    the zoom-dependent nodal shift of the lens calibration."""
    cols = np.asarray(camera_columns, dtype=float)
    rotation = continuous_quaternions(freed_camera_orientation(cols[:, 0], cols[:, 1], cols[:, 2]))
    return (
        lens.camera_location(cols[:, 3:6], rotation, cols[:, 6]),
        rotation,
        lens.focal_length_mm(cols[:, 6]),
        lens.focus_distance_m(cols[:, 7]),
    )


def bake_camera(
    scene: bpy.types.Scene,
    frames: np.ndarray,
    camera_columns: np.ndarray,
    lens: LensCalibration,
    action_name: str,
) -> bpy.types.Action:
    """Write the camera action for ``frames`` (scene frame numbers) and assign it."""
    camera = studio_camera(scene)
    data = camera.data
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = lens.sensor_width_mm
    data.dof.use_dof = True
    location, rotation, focal_length, focus = camera_channels(camera_columns, lens)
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
    scene.camera = camera
    return action
