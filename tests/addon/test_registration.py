"""The add-on loaded the way Blender loads an extension, and clean (re)registration."""

from __future__ import annotations

import sys

import pytest

pytestmark = pytest.mark.blender

HANDLER_LISTS = (
    "load_post",
    "load_pre",
    "save_pre",
    "save_post",
    "depsgraph_update_post",
    "frame_change_post",
    "frame_change_pre",
    "undo_post",
    "redo_post",
)


def _lucy_types(bpy):
    return sorted(name for name in dir(bpy.types) if name.startswith("LUCY_"))


def _handler_counts(bpy):
    return {name: len(getattr(bpy.app.handlers, name)) for name in HANDLER_LISTS}


def _lucy_handlers(bpy):
    """The add-on's own handlers (the live session's persistent load/undo handler)."""
    return sorted(
        f"{name}:{handler.__name__}"
        for name in HANDLER_LISTS
        for handler in getattr(bpy.app.handlers, name)
        if "lucy_live" in getattr(handler, "__module__", "")
    )


def test_loaded_as_an_extension(bpy, lucy_ext):
    assert lucy_ext.__name__ == "bl_ext.lucy_checkout.lucy_live"
    assert lucy_ext.__name__ in bpy.context.preferences.addons
    registration = sys.modules[f"{lucy_ext.__name__}.addon.registration"]
    assert all(cls.is_registered for cls in registration.CLASSES)
    assert hasattr(bpy.types.Scene, "lucy")
    assert hasattr(bpy.ops.lucy, "build_rig") and hasattr(bpy.ops.lucy, "setup_render")


def test_bundled_wheel_is_installed_for_the_extension(bpy, lucy_ext):
    # Blender installs the manifest's wheels into the user extensions' site-packages.
    import serial

    assert serial.VERSION == "3.5"


def test_register_unregister_register_leaves_nothing_stale(bpy, lucy_ext):
    module = lucy_ext.__name__
    registered = _lucy_types(bpy)
    handlers = _handler_counts(bpy)
    assert registered, "no LUCY_ classes registered"

    ours = _lucy_handlers(bpy)
    assert ours == [
        "load_post:after_load_or_undo",
        "redo_post:after_load_or_undo",
        "undo_post:after_load_or_undo",
    ]

    bpy.ops.preferences.addon_disable(module=module)
    assert _lucy_types(bpy) == []
    assert not hasattr(bpy.types.Scene, "lucy")
    assert _lucy_handlers(bpy) == []
    assert _handler_counts(bpy) == {
        name: count - sum(1 for h in ours if h.startswith(name + ":"))
        for name, count in handlers.items()
    }
    with pytest.raises(KeyError):
        bpy.ops.lucy.build_rig.get_rna_type()

    bpy.ops.preferences.addon_enable(module=module)
    assert _lucy_types(bpy) == registered
    assert hasattr(bpy.types.Scene, "lucy")
    assert _handler_counts(bpy) == handlers

    # a second cycle in a row stays clean too
    bpy.ops.preferences.addon_disable(module=module)
    bpy.ops.preferences.addon_enable(module=module)
    assert _lucy_types(bpy) == registered


def test_build_rig_operator(bpy, empty_scene):
    assert bpy.ops.lucy.build_rig() == {"FINISHED"}
    rig = bpy.data.objects["Lucy"]
    assert rig.type == "ARMATURE" and len(rig.data.bones) == 62
    assert not bpy.ops.lucy.build_rig.poll()  # one Lucy per file
    assert "UNDO" in bpy.types.LUCY_OT_build_rig.bl_options


def test_setup_render_operator_reads_scene_settings(bpy, empty_scene):
    settings = bpy.context.scene.lucy
    settings.render_width, settings.render_height = 640, 360
    settings.render_transparent = True
    assert bpy.ops.lucy.setup_render() == {"FINISHED"}
    render = bpy.context.scene.render
    assert (render.resolution_x, render.resolution_y) == (640, 360)
    assert render.film_transparent


FILE_OPERATORS = {
    "LUCY_OT_bake_take": "*.take",
    "LUCY_OT_live_load_profile": "*.json",
    "LUCY_OT_live_save_profile": "*.json",
    "LUCY_OT_camera_preset_save": "*.json",
    "LUCY_OT_camera_preset_load": "*.json",
    "LUCY_OT_save_bone_map": "*.json",
    "LUCY_OT_load_bone_map": "*.json",
    "LUCY_OT_tables_save": "*.json",
    "LUCY_OT_tables_load": "*.json",
}


@pytest.mark.parametrize(("operator", "glob"), FILE_OPERATORS.items())
def test_file_operators_get_a_path_and_their_file_type_from_one_mixin(
    bpy, lucy_ext, operator, glob
):
    """The file browser operators share one definition of ``filepath`` and ``invoke``; a
    Blender that stopped collecting a mixin's properties would register them without."""
    module, name = getattr(bpy.types, operator).bl_idname.split(".")
    properties = getattr(getattr(bpy.ops, module), name).get_rna_type().properties
    assert properties["filepath"].subtype == "FILE_PATH"
    assert properties["filter_glob"].default == glob
    assert properties["filter_glob"].is_hidden
