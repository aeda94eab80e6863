"""The live session's studio camera: each tick, the camera pose and the lens at their own
delays behind "now", from the receiver, through the lens calibration onto the Blender
camera (:class:`.studio_camera.StudioCameraDriver`, the driver the bake keys with).

The camera is held by name and looked up on every tick: undo and file loads invalidate
Python references to Blender data.
"""

from __future__ import annotations

import bpy

from ..core.lens import LensCalibration
from ..live import LiveCamera
from .studio_camera import STUDIO_CAMERA_NAME, StudioCameraDriver, studio_camera


class LiveStudioCamera:
    """Moves the Blender camera named :attr:`camera_name` (created as the studio camera
    when there is none) from the live FreeD stream."""

    def __init__(self, lens: LensCalibration, camera_name: str | None = None) -> None:
        self.driver = StudioCameraDriver(lens)
        self.camera_name = camera_name or STUDIO_CAMERA_NAME

    @property
    def lens(self) -> LensCalibration:
        return self.driver.lens

    @lens.setter
    def lens(self, lens: LensCalibration) -> None:
        """A new calibration applies from the next tick on."""
        self.driver = StudioCameraDriver(lens)

    def drive(
        self, scene: bpy.types.Scene, pose: LiveCamera | None, lens_state: LiveCamera | None
    ) -> None:
        """Put the camera pose ``pose`` and the lens of ``lens_state`` (each taken at its
        own delay by the caller) onto the camera. Nothing without data: before the
        stream's first camera state, or while the camera is lost (a FreeD camera that has
        not spoken yet comes as zeros with status lost): the scene keeps its own camera,
        or the last pose shown, never the origin and a lens of no data. A lens state
        without data takes the pose's lens."""
        if pose is None or not pose.valid:
            return
        if lens_state is None or not lens_state.valid:
            lens_state = pose
        frame = self.driver.frame(pose, lens_state)
        camera = bpy.data.objects.get(self.camera_name)
        if camera is None or camera.type != "CAMERA" or scene.camera != camera:
            # Once (and again after undo or a file load): settings that never change per
            # frame, and the scene camera, whose change rebuilds the depsgraph relations.
            if camera is None or camera.type != "CAMERA":
                camera = studio_camera(scene)
                self.camera_name = camera.name
            self.driver.set_up(scene, camera)
        self.driver.apply(camera, frame)
