"""Property groups: the add-on stores its settings under ``Scene.lucy`` and, per
armature, ``Armature.lucy`` (the bone map)."""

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


def _bone_map_edited(item, context) -> None:
    del context
    item.id_data.lucy.bone_map_kind = "custom"  # no longer what detection or a preset said


class LucyBoneMapItem(bpy.types.PropertyGroup):
    """One row of the bone map: a role and the bone that plays it (empty: unmapped)."""

    role: bpy.props.StringProperty(name="Role", description="The role the core knows")
    bone: bpy.props.StringProperty(
        name="Bone",
        description="The armature's bone that plays this role (empty: unmapped)",
        update=_bone_map_edited,
    )


class LucyArmatureSettings(bpy.types.PropertyGroup):
    """Per-armature Lucy Live settings: which bone plays which role."""

    bone_map: bpy.props.CollectionProperty(type=LucyBoneMapItem)
    bone_map_index: bpy.props.IntProperty(name="Active Role")
    bone_map_kind: bpy.props.StringProperty(
        name="Rig Kind", description="Where the bone map came from (detected kind or custom)"
    )


CLASSES = (LucySceneSettings, LucyBoneMapItem, LucyArmatureSettings)


def register_properties() -> None:
    bpy.types.Scene.lucy = bpy.props.PointerProperty(type=LucySceneSettings)
    bpy.types.Armature.lucy = bpy.props.PointerProperty(type=LucyArmatureSettings)


def unregister_properties() -> None:
    del bpy.types.Armature.lucy
    del bpy.types.Scene.lucy
