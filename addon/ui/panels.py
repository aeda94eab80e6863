"""The N-panel in the 3D viewport's sidebar, tab "Lucy"."""

from __future__ import annotations

import bpy

from ...common.body import BODY_POINTS
from ...rigs.lucy_layout import IK_FK_PROPERTY
from ..core.character import REQUIRED_ROLES

IK_CONTROLS = ("hand_ik.L", "hand_ik.R", "foot_ik.L", "foot_ik.R")


class LUCY_PT_main(bpy.types.Panel):
    bl_label = "Lucy Live"
    bl_idname = "LUCY_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"

    def draw(self, context):
        layout = self.layout
        layout.operator("lucy.build_rig", icon="ARMATURE_DATA")
        rig = context.scene.objects.get("Lucy")
        if rig is not None and rig.type == "ARMATURE":
            box = layout.box()
            box.label(text="IK/FK (1 = IK)")
            for name in IK_CONTROLS:
                pose_bone = rig.pose.bones.get(name)
                if pose_bone is not None and IK_FK_PROPERTY in pose_bone:
                    box.prop(pose_bone, f'["{IK_FK_PROPERTY}"]', text=name, slider=True)


class LUCY_PT_render(bpy.types.Panel):
    bl_label = "Render"
    bl_idname = "LUCY_PT_render"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    def draw(self, context):
        settings = context.scene.lucy
        layout = self.layout
        row = layout.row(align=True)
        row.prop(settings, "render_width")
        row.prop(settings, "render_height")
        layout.prop(settings, "render_fps")
        layout.prop(settings, "render_transparent")
        layout.operator("lucy.setup_render", icon="RENDER_STILL")


class LUCY_PT_takes(bpy.types.Panel):
    bl_label = "Takes"
    bl_idname = "LUCY_PT_takes"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    def draw(self, context):
        layout = self.layout
        layout.operator("lucy.bake_take", icon="ACTION")
        obj = context.object
        action = obj.animation_data.action if obj and obj.animation_data else None
        if action is not None and "lucy_bake" in action:
            layout.label(text=f"Baked: {action.name}", icon="CHECKMARK")


STATUS_ICONS = {"ok": "CHECKMARK", "stale": "TIME", "lost": "CANCEL", "none": "BLANK1"}
ON_AIR_ICONS = {
    "live": "REC",
    "holding": "PAUSE",
    "no signal": "CANCEL",
    "error": "ERROR",
    "waiting": "TIME",
    "stopped": "BLANK1",
}


def live_status_line(session) -> str:
    """One line for the panel: state, frames and applied per second, losses, and the
    network's send -> arrival (the director's figure is capture -> shown: its own line)."""
    status = session.status
    if status.state in ("stopped", "error"):
        return f"{status.state}: {status.message}" if status.message else status.state
    stats = session.receiver.stats()
    transit = (
        f"{stats.transit_median_ms:.1f}/{stats.transit_p95_ms:.1f} ms"
        if stats.transit_median_ms is not None
        else "- ms"
    )
    line = (
        f"{stats.frames_per_s:.0f} fps in, {stats.applied_per_s:.0f} shown, "
        f"lost {stats.lost_last_s}/s ({stats.lost} all), send -> arrival {transit}"
    )
    late = f" - {status.message}" if status.message and status.state == "live" else ""
    return f"{status.state}: {line}{late}"


def listening_lines(session, live) -> list[str]:
    """Where the running session listens, and, when the settings name another address
    or port (a file opened while live, an edit), that those apply at the next Start."""
    receiver = session.receiver
    running = f"{receiver.address}:{receiver.port}"
    lines = [f"listening on {running}"]
    if (live.address, live.port) != (receiver.address, receiver.port):
        lines.append(
            f"this file's Address/Port {live.address}:{live.port} apply at the next Start "
            f"(the session listens on {running})"
        )
    return lines


def draw_truth(layout, session) -> None:
    """The on-air line, every device's health (the bridge's own status of each device
    among them) and capture -> shown over the last second (:mod:`..live.on_air`)."""
    import time

    now = time.monotonic_ns()
    layout.label(
        text=f"on air: {session.on_air_line(now)}",
        icon=ON_AIR_ICONS.get(session.status.state, "QUESTION"),
    )
    box = layout.box()
    for line in session.device_lines(now):
        box.label(text=line.text, icon=STATUS_ICONS.get(line.state, "QUESTION"))
    layout.label(text=session.shown_latency.line(now), icon="TIME")
    for note in (session.status.file_note, session.status.settings_error):
        if note:
            layout.label(text=note, icon="ERROR")


def studio_clock_line(session) -> str:
    """The studio clock for the panel: locked (timecode, rate, frames shown, repeated and
    skipped against the frame clock, phase p99) or free (no timecode in the stream)."""
    status = session.status
    if not status.locked:
        return "free: no studio timecode in the stream (ticks on this machine's timer)"
    lock = session.frame_lock_stats()
    phase = (
        f", phase p99 {lock.phase_p99_frames:.2f} frame"
        if lock.phase_p99_frames is not None
        else ""
    )
    late = f", late {status.late}" if status.late else ""
    return (
        f"locked {status.timecode} @ {status.rate}: shown {lock.shown}, repeated "
        f"{lock.repeated}, skipped {lock.skipped}{late}{phase}"
    )


def performer_warnings(session) -> list[str]:
    """Lines for the panel: a clock far from the bridge's, performer ids the cast does
    not know (counted, never applied), performers bound to no rig."""
    status = session.status
    lines = [status.clock_warning] if status.clock_warning else []
    if status.unknown_performers:
        ids = ", ".join(f"{p} ({n} frames)" for p, n in sorted(status.unknown_performers.items()))
        lines.append(f"unknown performer ids, not applied: {ids}")
    if status.unbound_performers:
        ids = ", ".join(str(p) for p in status.unbound_performers)
        lines.append(f"performers driving no rig here: {ids}")
    return lines


class LUCY_UL_performers(bpy.types.UIList):
    """The Performers list: performer id and the rig it drives."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        row = layout.row(align=True)
        row.prop(item, "performer", text="")
        row.prop(item, "rig", text="")


class LUCY_PT_live(bpy.types.Panel):
    bl_label = "Live"
    bl_idname = "LUCY_PT_live"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    def draw(self, context):
        from ..blender.live_session import active_session
        from ..blender.live_settings import stored_profile

        live = context.scene.lucy.live
        session = active_session()
        layout = self.layout
        row = layout.row(align=True)
        row.prop(live, "address", text="")
        row.prop(live, "port", text="")
        row = layout.row(align=True)
        row.prop(live, "control_address")
        row.prop(live, "control_port", text="")
        if session is not None and session.status.control:
            layout.label(text=session.status.control)
        row = layout.row(align=True)
        row.prop(live, "rig")
        row.prop(live, "performer", text="")
        layout.label(text="More performers on the stream:")
        row = layout.row()
        row.template_list(
            "LUCY_UL_performers", "", live, "performers", live, "performer_index", rows=2
        )
        col = row.column(align=True)
        col.operator("lucy.live_performer_add", icon="ADD", text="")
        col.operator("lucy.live_performer_remove", icon="REMOVE", text="")
        col.operator("lucy.live_performers_load", icon="FILE", text="")
        col.operator("lucy.live_performers_save", icon="EXPORT", text="")
        row = layout.row(align=True)
        row.prop(live, "method", text="")
        row.prop(live, "target", text="")
        # The performer profile: the session's, else the one kept in the .blend (the bakes
        # use it too, so it can be loaded and saved with no session running).
        profile = session.profile if session is not None else None
        if profile is None:
            profile = stored_profile(live)
        if profile is not None:
            layout.label(text=f"Performer: {profile.name} ({profile.height:.2f} m)")
        row = layout.row(align=True)
        row.operator("lucy.live_load_profile", icon="FILE")
        row.operator("lucy.live_save_profile", icon="EXPORT")
        # The delays, with or without a session: a running one takes an edit on its
        # next tick (live_settings.follow_settings).
        col = layout.column(align=True)
        col.prop(live, "body_delay")
        col.prop(live, "camera_delay")
        col.prop(live, "lens_delay")
        if session is None:
            layout.operator("lucy.live_start", icon="PLAY")
            return
        layout.operator("lucy.live_stop", icon="PAUSE")
        for index, line in enumerate(listening_lines(session, live)):
            layout.label(text=line, icon="ERROR" if index else "NONE")
        draw_truth(layout, session)
        layout.label(text=live_status_line(session))
        layout.label(text=studio_clock_line(session), icon="TIME")
        for line in performer_warnings(session):
            layout.label(text=line, icon="ERROR")
        if session.receiver.running:
            stats = session.receiver.stats()
            grid = layout.grid_flow(columns=4, even_columns=True)
            for name, health in zip(BODY_POINTS, stats.point_status, strict=False):
                grid.label(text=name, icon=STATUS_ICONS.get(health, "QUESTION"))
        replaced = session.replaced_readings()
        if any(replaced.values()):
            counts = ", ".join(f"{reason} {count}" for reason, count in replaced.items())
            layout.label(text=f"Readings held: {counts}", icon="ERROR")
        if session.receiver.recording_failure:  # a full disk: said at once, on air goes on
            layout.label(
                text=f"Recording stopped: {session.receiver.recording_failure}", icon="ERROR"
            )
        if session.receiver.recording:
            elapsed = session.recording_elapsed_s()
            layout.operator(
                "lucy.live_record", text=f"Stop and Bake ({elapsed:.1f} s)", icon="SNAP_FACE"
            )
        else:
            layout.operator("lucy.live_record", text="Record", icon="REC")


class LUCY_PT_calibration(bpy.types.Panel):
    bl_label = "Performer Calibration"
    bl_idname = "LUCY_PT_calibration"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_live"

    @classmethod
    def poll(cls, context):
        from ..blender.live_session import active_session

        return active_session() is not None

    def draw(self, context):
        from ..blender.live_session import active_session

        session = active_session()
        live = context.scene.lucy.live
        layout = self.layout
        wizard = session.calibration
        if wizard is None:
            row = layout.row(align=True)
            row.prop(live, "calibration_performer")
            row.prop(live, "calibration_height")
            row.prop(live, "calibration_countdown")
            row.prop(live, "calibration_hold")
            layout.operator("lucy.calibrate_start", icon="OUTLINER_OB_ARMATURE")
            if session.last_calibration_message:
                layout.label(text=session.last_calibration_message, icon="CHECKMARK")
            return
        steps = wizard.session.steps
        index = wizard.session.index
        step = wizard.session.current
        if step is None:  # every step captured, but the profile could not be made
            layout.label(text=wizard.message, icon="ERROR")
        else:
            layout.label(text=f"Step {index + 1} of {len(steps)}: {step.name}")
            layout.label(text=step.instruction)
        left = wizard.countdown_left()
        if left > 0.0:
            layout.label(text=f"Get into the pose: {left:.1f} s", icon="TIME")
        else:
            status = wizard.status
            progress = status.progress if status is not None else 0.0
            still = "holding still" if status is not None and status.still else "hold still"
            layout.label(text=f"{still}: {progress * 100:.0f}%", icon="REC")
        if wizard.message:
            layout.label(text=wizard.message)
        grid = layout.grid_flow(columns=2, even_columns=True)
        for i, done in enumerate(steps):
            grid.label(text=done.name, icon="CHECKMARK" if i < index else "BLANK1")
        row = layout.row(align=True)
        row.operator("lucy.calibrate_redo", icon="LOOP_BACK")
        row.operator("lucy.calibrate_cancel", icon="CANCEL")


class LUCY_PT_live_camera(bpy.types.Panel):
    bl_label = "Studio Camera"
    bl_idname = "LUCY_PT_live_camera"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_live"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        live = context.scene.lucy.live
        layout = self.layout
        layout.prop(live, "drive_camera")
        layout.prop(live, "camera")
        layout.prop(live, "sensor_width")
        layout.prop(live, "mount_offset")
        layout.prop(live, "nodal_shift_tele")
        row = layout.row(align=True)
        row.prop(live, "zoom_min")
        row.prop(live, "zoom_max")
        row = layout.row(align=True)
        row.prop(live, "focus_min")
        row.prop(live, "focus_max")
        row = layout.row(align=True)
        row.operator("lucy.camera_preset_save", icon="EXPORT")
        row.operator("lucy.camera_preset_load", icon="IMPORT")


# The map lists the required roles first (core.bone_map.ROLES): a character needs those.
REQUIRED_ROLE_COUNT = len(REQUIRED_ROLES)


class LUCY_UL_bone_map(bpy.types.UIList):
    """Bone map rows: the role, and the bone playing it (red while a needed one is empty)."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        del icon, active_data, active_property
        row = layout.row(align=True)
        row.alert = not item.bone and index < REQUIRED_ROLE_COUNT
        row.label(text=item.role)
        row.prop_search(item, "bone", data.id_data, "bones", text="")


class LUCY_PT_bone_map(bpy.types.Panel):
    bl_label = "Bone Map"
    bl_idname = "LUCY_PT_bone_map"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "ARMATURE"

    def draw(self, context):
        layout = self.layout
        settings = context.object.data.lucy
        row = layout.row(align=True)
        row.operator("lucy.detect_bone_map", icon="VIEWZOOM")
        row.operator("lucy.load_bone_map", text="", icon="IMPORT")
        row.operator("lucy.save_bone_map", text="", icon="EXPORT")
        if len(settings.bone_map) == 0:
            layout.label(text="Not mapped yet: Detect (bakes detect it too)", icon="INFO")
        else:
            unmapped = [item.role for item in settings.bone_map if not item.bone]
            needed = [
                item.role for item in settings.bone_map[:REQUIRED_ROLE_COUNT] if not item.bone
            ]
            layout.label(text=f"Kind: {settings.bone_map_kind or 'custom'}")
            if needed:
                layout.label(text=f"Needed, unmapped: {', '.join(needed)}", icon="ERROR")
            layout.label(text=f"Unmapped roles: {len(unmapped)}")
            layout.template_list(
                "LUCY_UL_bone_map", "", settings, "bone_map", settings, "bone_map_index", rows=8
            )
        layout.operator("lucy.place_landmarks", icon="EMPTY_AXIS")


class LUCY_UL_table_rows(bpy.types.UIList):
    """Table rows: name, performer value, character value; a row's problem in red."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        del context, icon, active_data, active_property
        from ..blender.tables_editor import problems

        problem = problems(data.id_data, data.name)[index]
        row = layout.row(align=True)
        row.alert = problem is not None
        row.prop(item, "name", text="", emboss=False)
        row.prop(item, "performer", text="")
        row.prop(item, "character", text="")
        if problem is not None:
            row.label(text="", icon="ERROR")


class LUCY_PT_tables(bpy.types.Panel):
    bl_label = "Correspondence Tables"
    bl_idname = "LUCY_PT_tables"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Lucy"
    bl_parent_id = "LUCY_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return _table_rig(context) is not None

    def draw(self, context):
        from ..blender.live_session import active_session
        from ..blender.tables_editor import curve_for_panel, problems

        rig = _table_rig(context)
        settings = rig.data.lucy
        layout = self.layout
        layout.prop(settings, "table")
        group = settings.tables.get(settings.table)
        if group is None:
            layout.label(text="Default tables in use (from the profile and landmarks)")
        else:
            layout.template_list("LUCY_UL_table_rows", "", group, "rows", group, "row_index")
            row = layout.row(align=True)
            row.operator("lucy.table_row_add", icon="ADD", text="")
            row.operator("lucy.table_row_remove", icon="REMOVE", text="")
            row.operator("lucy.table_row_move", icon="TRIA_UP", text="").direction = "UP"
            row.operator("lucy.table_row_move", icon="TRIA_DOWN", text="").direction = "DOWN"
            for index, problem in enumerate(problems(rig, settings.table)):
                if problem is not None:
                    layout.label(text=f"Row {index}: {problem}", icon="ERROR")
            node = curve_for_panel()
            if node is not None:
                layout.template_curve_mapping(node, "mapping")
        session = active_session()
        if session is not None:
            value = session.live_table_value(settings.table)
            if value is not None:
                layout.label(text=f"Live: performer {value[0]:+.3f} -> character {value[1]:+.3f}")
            layout.operator("lucy.table_capture_row", icon="REC")
        row = layout.row(align=True)
        row.operator("lucy.tables_reset", icon="LOOP_BACK")
        row.operator("lucy.tables_load", text="", icon="IMPORT")
        row.operator("lucy.tables_save", text="", icon="EXPORT")


def _table_rig(context):
    obj = context.object
    if obj is not None and obj.type == "ARMATURE":
        return obj
    rig = context.scene.objects.get("Lucy")
    return rig if rig is not None and rig.type == "ARMATURE" else None


CLASSES = (
    LUCY_PT_main,
    LUCY_UL_performers,
    LUCY_PT_live,
    LUCY_PT_calibration,
    LUCY_PT_live_camera,
    LUCY_PT_render,
    LUCY_PT_takes,
    LUCY_UL_bone_map,
    LUCY_PT_bone_map,
    LUCY_UL_table_rows,
    LUCY_PT_tables,
)
