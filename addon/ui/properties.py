"""Property groups: the add-on stores its settings under ``Scene.lucy`` and, per
armature, ``Armature.lucy`` (the bone map)."""

from __future__ import annotations

import bpy

from ..core.methods import DriveTarget, RetargetMethod
from ..core.tables import TABLE_NAMES

METHOD_ITEMS = (
    (RetargetMethod.TABLES.value, "Correspondence Tables", "Retarget by meaning (contacts kept)"),
    (RetargetMethod.NAIVE.value, "Naive", "Copy the performer's joint angles (baseline)"),
)
# Each item's number is fixed (a .blend stores an enum by number): "ik" and "fk" keep the
# 0 and 1 they had before "auto" came first in the list.
TARGET_ITEMS = (
    (
        DriveTarget.AUTO.value,
        "Auto",
        "The rig's own IK controls where it has them, else its FK bones",
        "NONE",
        2,
    ),
    (
        DriveTarget.IK.value,
        "IK Controls",
        "Hand and foot targets, poles and torso (Blender's IK solves)",
        "NONE",
        0,
    ),
    (DriveTarget.FK.value, "FK Bones", "Every bone's rotation", "NONE", 1),
)


def _is_armature(_self, obj) -> bool:
    return obj.type == "ARMATURE"


def _is_camera(_self, obj) -> bool:
    return obj.type == "CAMERA"


class LucyPerformerBinding(bpy.types.PropertyGroup):
    """One more performer of the bridge's stream and the armature it drives live (the
    first performer drives Lucy > Live > Rig)."""

    performer: bpy.props.IntProperty(
        name="Performer",
        description="The performer's id on the bridge's stream (its place in the cast)",
        default=1,
        min=0,
        max=254,
    )
    rig: bpy.props.PointerProperty(
        name="Rig",
        type=bpy.types.Object,
        poll=_is_armature,
        description="The character this performer drives",
    )
    profile_json: bpy.props.StringProperty(
        name="Profile", description="This performer's profile (JSON)", options={"HIDDEN"}
    )


class LucyLiveSettings(bpy.types.PropertyGroup):
    """The live session and the studio camera's calibration, saved in the .blend.

    The camera calibration (mount, nodal shift, encoder ranges, sensor) is what a studio
    measures once; it is exported and imported as a JSON preset (the lens calibration
    format of ``lucy_live.addon.core.lens``)."""

    address: bpy.props.StringProperty(
        name="Address",
        description="Address the bridge sends frames to: this machine's loopback, or a "
        "multicast group such as 239.255.76.67",
        default="127.0.0.1",
    )
    port: bpy.props.IntProperty(
        name="Port",
        description="UDP port of the frames (status on port + 1)",
        default=47474,
        min=1,
        max=65534,
    )
    control_address: bpy.props.StringProperty(
        name="Render Nodes",
        description="Publish this session's tables, profiles, delays, lens, method and "
        "target to render nodes at this address (a multicast group reaches every node); "
        "empty: publish nothing",
        default="",
    )
    control_port: bpy.props.IntProperty(
        name="Control Port",
        description="UDP port of the render nodes' control channel",
        default=47476,
        min=1,
        max=65535,
    )
    rig: bpy.props.PointerProperty(
        name="Rig",
        type=bpy.types.Object,
        poll=_is_armature,
        description="The character the performer drives",
    )
    performer: bpy.props.IntProperty(
        name="Performer",
        description="The performer id on the bridge's stream that drives Rig (0: the first)",
        default=0,
        min=0,
        max=254,
    )
    performers: bpy.props.CollectionProperty(type=LucyPerformerBinding)
    calibration_performer: bpy.props.IntProperty(
        name="Performer",
        description="The performer id to calibrate (each performer has its own profile)",
        default=0,
        min=0,
        max=254,
    )
    performer_index: bpy.props.IntProperty(name="Active Performer")
    camera: bpy.props.PointerProperty(
        name="Camera",
        type=bpy.types.Object,
        poll=_is_camera,
        description="The camera the studio camera's tracking drives (empty: 'Studio camera')",
    )
    drive_camera: bpy.props.BoolProperty(
        name="Drive Camera", description="Move the camera from the FreeD tracking", default=True
    )
    method: bpy.props.EnumProperty(
        name="Method", items=METHOD_ITEMS, default=RetargetMethod.TABLES.value
    )
    target: bpy.props.EnumProperty(name="Drive", items=TARGET_ITEMS, default=DriveTarget.AUTO.value)
    body_delay: bpy.props.FloatProperty(
        name="Body Delay",
        description="Frames (at the scene's rate) the body is shown late",
        default=2.0,
        min=0.0,
        max=30.0,
    )
    camera_delay: bpy.props.FloatProperty(
        name="Camera Delay",
        description="Frames the camera pose is taken late",
        default=2.0,
        min=0.0,
        max=30.0,
    )
    lens_delay: bpy.props.FloatProperty(
        name="Lens Delay",
        description="Frames zoom and focus are taken late",
        default=2.0,
        min=0.0,
        max=30.0,
    )
    calibration_height: bpy.props.FloatProperty(
        name="Performer Height",
        description="About how tall the performer is (sets the "
        "stillness thresholds until the reference pose measures it)",
        default=1.70,
        min=1.0,
        max=2.3,
        unit="LENGTH",
    )
    calibration_countdown: bpy.props.FloatProperty(
        name="Countdown",
        description="Seconds to get into each pose before it is captured",
        default=3.0,
        min=0.0,
        max=10.0,
    )
    calibration_hold: bpy.props.FloatProperty(
        name="Hold",
        description="Seconds the performer holds each pose still before it is captured",
        default=1.0,
        min=0.2,
        max=5.0,
    )
    profile_json: bpy.props.StringProperty(
        name="Performer Profile",
        description="The performer profile in use (JSON)",
        options={"HIDDEN"},
    )
    take_folder: bpy.props.StringProperty(
        name="Takes",
        subtype="DIR_PATH",
        default="//takes/",
        description="Where recorded takes are written",
    )
    # The studio camera's calibration.
    sensor_width: bpy.props.FloatProperty(
        name="Sensor Width",
        description="Active sensor width in mm (2/3-inch 16:9: 9.59)",
        default=9.59,
        min=1.0,
        max=100.0,
        unit="CAMERA",
    )
    mount_offset: bpy.props.FloatVectorProperty(
        name="Mount Offset",
        size=3,
        subtype="TRANSLATION",
        unit="LENGTH",
        description="Entrance pupil from the tracked point, in the camera's axes (x right, "
        "y up, z back), at the widest zoom",
    )
    nodal_shift_tele: bpy.props.FloatProperty(
        name="Nodal Shift at Tele",
        unit="LENGTH",
        description="How far the entrance pupil moves forward from wide to full zoom "
        "(linear in the zoom encoder)",
    )
    zoom_min: bpy.props.IntProperty(name="Zoom Min", default=0x555, min=0)
    zoom_max: bpy.props.IntProperty(name="Zoom Max", default=0xFFF, min=1)
    focus_min: bpy.props.IntProperty(name="Focus Min", default=0x555, min=0)
    focus_max: bpy.props.IntProperty(name="Focus Max", default=0xFFF, min=1)
    lens_tables_json: bpy.props.StringProperty(
        name="Lens Tables",
        options={"HIDDEN"},
        description="Zoom -> focal length and focus -> distance tables (JSON); empty: the "
        "default 20x zoom",
    )


class LucySceneSettings(bpy.types.PropertyGroup):
    """Scene-level Lucy Live settings: render setup and the live session (``live``)."""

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
    live: bpy.props.PointerProperty(type=LucyLiveSettings)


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


def _tables_edited(item, context) -> None:
    """Any edit of a table row: the live session and the next bake use it at once (the
    live tick compares this counter, a cheap int, instead of re-reading every row)."""
    del context
    from ..blender.tables_editor import refresh_curve

    item.id_data.lucy.tables_revision += 1
    refresh_curve(item.id_data)


def _table_chosen(settings, context) -> None:
    del context
    from ..blender.tables_editor import refresh_curve

    refresh_curve(settings.id_data)


TABLE_ITEMS = tuple((name, name, f"Correspondence table {name}") for name in TABLE_NAMES)


class LucyTableRow(bpy.types.PropertyGroup):
    """One row of a correspondence table: a named key pose or landmark, the performer's
    normalised value and the character's."""

    name: bpy.props.StringProperty(
        name="Name",
        description="A landmark (LM-...), a key pose or user:<name>",
        update=_tables_edited,
    )
    performer: bpy.props.FloatProperty(
        name="Performer",
        description="The performer's normalised value",
        precision=3,
        update=_tables_edited,
    )
    character: bpy.props.FloatProperty(
        name="Character",
        description="The character's normalised value",
        precision=3,
        update=_tables_edited,
    )


class LucyTable(bpy.types.PropertyGroup):
    """One of the fifteen correspondence tables (``name`` is its table name)."""

    name: bpy.props.StringProperty(name="Table")
    rows: bpy.props.CollectionProperty(type=LucyTableRow)
    row_index: bpy.props.IntProperty(name="Active Row")


class LucyArmatureSettings(bpy.types.PropertyGroup):
    """Per-armature Lucy Live settings: which bone plays which role, and the character's
    correspondence tables (empty: the defaults from the performer and the landmarks)."""

    tables: bpy.props.CollectionProperty(type=LucyTable)
    table: bpy.props.EnumProperty(name="Table", items=TABLE_ITEMS, update=_table_chosen)
    tables_revision: bpy.props.IntProperty(name="Tables Revision", options={"HIDDEN"})

    bone_map: bpy.props.CollectionProperty(type=LucyBoneMapItem)
    bone_map_index: bpy.props.IntProperty(name="Active Role")
    bone_map_kind: bpy.props.StringProperty(
        name="Rig Kind", description="Where the bone map came from (detected kind or custom)"
    )


CLASSES = (
    LucyPerformerBinding,
    LucyLiveSettings,
    LucySceneSettings,
    LucyBoneMapItem,
    LucyTableRow,
    LucyTable,
    LucyArmatureSettings,
)


def register_properties() -> None:
    bpy.types.Scene.lucy = bpy.props.PointerProperty(type=LucySceneSettings)
    bpy.types.Armature.lucy = bpy.props.PointerProperty(type=LucyArmatureSettings)


def unregister_properties() -> None:
    del bpy.types.Armature.lucy
    del bpy.types.Scene.lucy
