"""The studio camera: a FreeD camera state, through the lens calibration, into the Blender
camera's pose and lens settings. One driver for the bake (a take's frames at once) and the
live tick (one frame).

FreeD gives pan, tilt, roll (degrees), the head's position x, y, z (metres, studio frame =
Blender's) and raw zoom and focus encoder counts. The Blender camera gets its location
(the lens's entrance pupil: the position plus the mount offset and the zoom-dependent
nodal shift), its rotation as a quaternion (w, x, y, z), the focal length (mm) and the
depth-of-field focus distance (m); the sensor width and fit and depth of field are set
once (:meth:`StudioCameraDriver.set_up`).
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from ..core.lens import LensCalibration, freed_camera_orientation
from ..core.pose_space import continuous_quaternions

STUDIO_CAMERA_NAME = "Studio camera"

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]


def studio_camera(scene: bpy.types.Scene) -> bpy.types.Object:
    """The scene's studio camera object (created on first use), quaternion rotation."""
    camera = bpy.data.objects.get(STUDIO_CAMERA_NAME)
    if camera is None:
        data = bpy.data.cameras.new(STUDIO_CAMERA_NAME)
        camera = bpy.data.objects.new(STUDIO_CAMERA_NAME, data)
        scene.collection.objects.link(camera)
    camera.rotation_mode = "QUATERNION"
    return camera


@dataclass(frozen=True)
class CameraFrame:
    """The Blender camera at one moment: ``location`` (x, y, z) m, ``rotation`` (w, x, y,
    z), ``focal_length_mm``, ``focus_distance_m``."""

    location: Vector3
    rotation: Quaternion
    focal_length_mm: float
    focus_distance_m: float


@dataclass(frozen=True)
class StudioCameraDriver:
    """FreeD camera states into Blender camera settings through ``lens``."""

    lens: LensCalibration

    def channels(
        self, camera_columns: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A take's frames at once: (location (N, 3) m, rotation (N, 4) (w, x, y, z), signs
        continuous from frame to frame, lens (N,) mm, focus (N,) m) from camera columns
        (N, 8): pan, tilt, roll (degrees), x, y, z (m), zoom, focus (counts)."""
        cols = np.asarray(camera_columns, dtype=float)
        rotation = continuous_quaternions(
            freed_camera_orientation(cols[:, 0], cols[:, 1], cols[:, 2])
        )
        lens = self.lens
        return (
            lens.camera_location(cols[:, 3:6], rotation, cols[:, 6]),
            rotation,
            lens.focal_length_mm(cols[:, 6]),
            lens.focus_distance_m(cols[:, 7]),
        )

    def frame(self, pose, lens_state=None) -> CameraFrame:
        """One frame (the live tick, on floats): the pose (pan, tilt, roll, position) of
        ``pose`` and the zoom and focus of ``lens_state`` (default ``pose``), each a FreeD
        state such as :class:`..live.LiveCamera`."""
        lens_state = pose if lens_state is None else lens_state
        location, rotation, focal_length, focus = self.lens.camera_one(
            pose.pan, pose.tilt, pose.roll, pose.position, lens_state.zoom, lens_state.focus
        )
        return CameraFrame(location, rotation, focal_length, focus)

    def set_up(self, scene: bpy.types.Scene, camera: bpy.types.Object) -> None:
        """What never changes from frame to frame: quaternion rotation, the sensor (width
        from the lens calibration, fitted horizontally), depth of field on; and ``camera``
        as the scene's camera (a change there rebuilds the depsgraph relations, so a live
        session does this once, not every tick)."""
        camera.rotation_mode = "QUATERNION"
        data = camera.data
        data.sensor_fit = "HORIZONTAL"
        data.sensor_width = self.lens.sensor_width_mm
        data.dof.use_dof = True
        scene.camera = camera

    @staticmethod
    def apply(camera: bpy.types.Object, frame: CameraFrame) -> None:
        """Put one frame onto ``camera`` (its object and its camera data)."""
        camera.location = frame.location
        camera.rotation_quaternion = frame.rotation
        camera.data.lens = frame.focal_length_mm
        camera.data.dof.focus_distance = frame.focus_distance_m
