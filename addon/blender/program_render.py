"""TEMPORARY stand-in (replaced by the render branch)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import bpy


@dataclass(frozen=True)
class ProgramOptions:
    engine: str = "workbench"
    resolution: tuple[int, int] = (480, 270)
    background: str = "transparent"
    samples: int = 1
    file_format: str = "PNG"


def setup_program_render(scene, options):
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = options.resolution
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"


class ProgramRenderer:
    def __init__(self, scene_name, options):
        self.scene_name = scene_name

    def render(self):
        t = time.perf_counter()
        bpy.ops.render.render()
        return {"depsgraph": 0.0, "render": time.perf_counter() - t}

    def write(self, path):
        t = time.perf_counter()
        tmp = path.with_name(path.name + ".partial" + path.suffix)
        bpy.data.images["Render Result"].save_render(str(tmp))
        os.replace(tmp, path)
        return time.perf_counter() - t

    def pixels(self):
        raise NotImplementedError
