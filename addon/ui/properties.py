"""Property groups: everything the add-on stores lives under ``Scene.lucy``."""

from __future__ import annotations

import bpy


class LucySceneSettings(bpy.types.PropertyGroup):
    """Scene-level Lucy Live settings (render setup for now)."""

    render_width: bpy.props.IntProperty(
        name="Width", description="Render width in pixels", default=1920, min=4, max=16384
    )
    render_height: bpy.props.IntProperty(
        name="Height", description="Render height in pixels", default=1080, min=4, max=16384
    )
    render_fps: bpy.props.IntProperty(
        name="Frame Rate", description="Frames per second", default=30, min=1, max=240
    )
    render_transparent: bpy.props.BoolProperty(
        name="Transparent",
        description="Render with transparent film instead of the key-blue background",
        default=False,
    )


CLASSES = (LucySceneSettings,)


def register_properties() -> None:
    bpy.types.Scene.lucy = bpy.props.PointerProperty(type=LucySceneSettings)


def unregister_properties() -> None:
    del bpy.types.Scene.lucy
