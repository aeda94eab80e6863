"""Operators: thin wrappers that gather options and call plain functions."""

from __future__ import annotations

import contextlib
import functools

import bpy

from ...common.body import LANDMARKS as LANDMARK_NAMES
from ...common.wire import PERFORMER_MAX
from ...rigs.build_lucy import ARMATURE_NAME, build_lucy_rig
from ..blender.bake import MAXFRAME
from ..blender.render_setup import RenderOptions, setup_render
from ..core.methods import DriveTarget, RetargetMethod
from .properties import METHOD_ITEMS, TARGET_ITEMS

# The errors an operator shows the user and is cancelled by: the project's own (all
# ValueError subclasses: a bad take, profile, table, preset or calibration step) and the
# system's (OSError: a file or a socket). Any other exception is a programming error and
# goes through to Blender, which prints its traceback.
USER_ERRORS = (OSError, ValueError)

NO_PROFILE = "no performer profile: start live, calibrate or load one"


class OperatorError(Exception):
    """A failure that is no exception of its own (nothing to save, no live frame):
    raised in an operator's body, it cancels the operator with its message."""


def reports_errors(execute):
    """Wrap an operator's ``execute(self, context)``: an :class:`OperatorError` or one of
    :data:`USER_ERRORS` becomes one ``self.report({"ERROR"}, str(error))`` and
    ``{"CANCELLED"}`` (a script calling ``bpy.ops`` gets a RuntimeError with the message);
    anything else is raised unchanged. The wrapper keeps the ``(self, context)`` signature
    Blender checks when it registers the class."""

    @functools.wraps(execute)
    def execute_reporting_errors(self, context):
        try:
            return execute(self, context)
        except (OperatorError, *USER_ERRORS) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}

    return execute_reporting_errors


@contextlib.contextmanager
def _progress_bar(context):
    """Blender's progress bar over a long step: yields ``progress(fraction, message)``
    (fraction 0..1; the bar shows no text, so the message is dropped) and ends the bar
    however the step ends."""
    wm = context.window_manager

    def progress(fraction: float, message: str) -> None:
        wm.progress_update(int(fraction * 100))

    wm.progress_begin(0, 100)
    try:
        yield progress
    finally:
        wm.progress_end()


def _reporter(operator):
    """``report(level, message)`` for the plain functions: the operator's own report."""

    def report(level: str, message: str) -> None:
        operator.report({level}, message)

    return report


class _FileBrowser:
    """What the operators that read or write a file share: ``filepath``, chosen in the
    file browser when run from the UI (given directly from Python or a test), and, for a
    save, :meth:`default_name` to propose one. The file type is ``filter_glob``'s default
    (JSON unless a subclass redefines it)."""

    filepath: bpy.props.StringProperty(name="File", subtype="FILE_PATH")
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    def default_name(self, context) -> str:
        """The file name proposed when none is given yet ("" proposes none)."""
        return ""

    def invoke(self, context, event):
        if not self.filepath:
            self.filepath = self.default_name(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}


class LUCY_OT_build_rig(bpy.types.Operator):
    """Build the Lucy skeleton rig (armature, bone meshes, IK controls, landmarks)"""

    bl_idname = "lucy.build_rig"
    bl_label = "Build Lucy Rig"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT" and ARMATURE_NAME not in bpy.data.objects

    def execute(self, context):
        arm = build_lucy_rig(context.scene)
        self.report({"INFO"}, f"Lucy built with {len(arm.data.bones)} bones")
        return {"FINISHED"}


class LUCY_OT_setup_render(bpy.types.Operator):
    """Set up EEVEE to render Lucy over key blue (or transparent) for keying"""

    bl_idname = "lucy.setup_render"
    bl_label = "Set Up Keying Render"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.lucy
        options = RenderOptions(
            resolution=(settings.render_width, settings.render_height),
            fps=settings.render_fps,
            transparent=settings.render_transparent,
        )
        setup_render(context.scene, options)
        self.report({"INFO"}, "Keying render set up (EEVEE, Standard view, key blue)")
        return {"FINISHED"}


def _rig_for(context) -> bpy.types.Object | None:
    """The armature to work on: the active object if it is one, else the scene's Lucy."""
    obj = context.object
    if obj is not None and obj.type == "ARMATURE":
        return obj
    rig = context.scene.objects.get(ARMATURE_NAME)
    return rig if rig is not None and rig.type == "ARMATURE" else None


class LUCY_OT_bake_take(_FileBrowser, bpy.types.Operator):
    """Bake a recorded take into an editable action on the rig (and the studio camera)"""

    bl_idname = "lucy.bake_take"
    bl_label = "Bake Take"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: bpy.props.StringProperty(default="*.take", options={"HIDDEN"})
    method: bpy.props.EnumProperty(
        name="Method", items=METHOD_ITEMS, default=RetargetMethod.TABLES.value
    )
    target: bpy.props.EnumProperty(name="Keys", items=TARGET_ITEMS, default=DriveTarget.AUTO.value)
    check_bones: bpy.props.BoolProperty(  # not "check": Operator.check is a callback
        name="Check",
        description="After the bake, check that the mapped bones move with the take; a bake "
        "they do not follow (constraints override the keys) is taken back with the reason",
        default=True,
    )
    fps: bpy.props.IntProperty(
        name="Frame Rate", description="0 keeps the scene's frame rate", default=0, min=0
    )
    nla_strip: bpy.props.BoolProperty(name="NLA Strip", description="Also push to an NLA strip")
    at_timecode: bpy.props.BoolProperty(
        name="At Timecode",
        description="Key at the take's timecode frames (frames since midnight) when the rate "
        "is the timecode's; off: from Start Frame",
        default=True,
    )
    start_frame: bpy.props.IntProperty(
        name="Start Frame",
        description="The first key's frame when not at timecode",
        default=1,
        min=0,
        max=MAXFRAME,
    )
    performer: bpy.props.IntProperty(
        name="Performer",
        description="The performer (an id of the take's cast) whose frames are baked onto "
        "the rig: 0 is the first or only performer",
        default=0,
        min=0,
        max=PERFORMER_MAX,
    )

    @classmethod
    def poll(cls, context):
        return context.mode in {"OBJECT", "POSE"} and _rig_for(context) is not None

    @reports_errors
    def execute(self, context):
        from ..blender.bake import BakeOptions
        from ..commands import bake_checked

        options = BakeOptions(
            method=self.method,
            target=self.target,
            fps=self.fps or None,
            nla_strip=self.nla_strip,
            start_frame=None if self.at_timecode else self.start_frame,
            performer=self.performer,
        )
        with _progress_bar(context) as progress:
            rig = _rig_for(context)
            bake_checked(
                self.filepath,
                rig,
                context.scene,
                options,
                _reporter(self),
                progress,
                check=self.check_bones,
            )
        return {"FINISHED"}


# -- live session -------------------------------------------------------------------------


class LUCY_OT_live_start(bpy.types.Operator):
    """Receive the bridge's frames and drive the rig and the camera live"""

    bl_idname = "lucy.live_start"
    bl_label = "Start Live"

    @classmethod
    def poll(cls, context):
        from ..blender.live_session import active_session

        return active_session() is None

    @reports_errors
    def execute(self, context):
        from ..blender.live_session import start_session
        from ..blender.live_settings import session_from_settings

        session = start_session(session_from_settings(context.scene))
        self.report({"INFO"}, f"Live: {session.status.message}")
        return {"FINISHED"}


class LUCY_OT_live_stop(bpy.types.Operator):
    """Stop the live session (closes the socket; a recording is kept, not baked)"""

    bl_idname = "lucy.live_stop"
    bl_label = "Stop Live"

    @classmethod
    def poll(cls, context):
        from ..blender.live_session import active_session

        return active_session() is not None

    def execute(self, context):
        from ..blender.live_session import active_session, stop_session
        from ..blender.live_settings import store_profiles

        session = active_session()
        store_profiles(context.scene, session)  # every performer's, kept in the .blend
        stop_session()
        return {"FINISHED"}


class LUCY_OT_live_record(bpy.types.Operator):
    """Record the live take; pressed again, stop and bake it into an action"""

    bl_idname = "lucy.live_record"
    bl_label = "Record"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        from ..blender.live_session import active_session

        return active_session() is not None

    @reports_errors
    def execute(self, context):
        from ..blender.live_session import active_session
        from ..blender.live_settings import new_take_path, store_profiles

        session = active_session()
        if not session.receiver.recording:
            status = session.bridge_status
            path = new_take_path(context.scene, status.timecode_now() if status else None)
            session.start_recording(path)
            self.report({"INFO"}, f"Recording to {path}")
            return {"FINISHED"}
        with _progress_bar(context) as progress:
            result = session.stop_recording_and_bake(
                context.scene, progress=progress, report=_reporter(self)
            )
        store_profiles(context.scene, session)
        self.report({"INFO"}, f"Baked {result.frames} frames into {result.action.name!r}")
        return {"FINISHED"}


class LUCY_OT_live_load_profile(_FileBrowser, bpy.types.Operator):
    """Load a performer profile (JSON) for the live session and the next bakes"""

    bl_idname = "lucy.live_load_profile"
    bl_label = "Load Profile"
    bl_options = {"REGISTER", "UNDO"}

    @reports_errors
    def execute(self, context):
        from ..blender.live_session import active_session
        from ..blender.live_settings import store_profile
        from ..core.profile import PerformerProfile

        profile = PerformerProfile.load(bpy.path.abspath(self.filepath))
        store_profile(context.scene.lucy.live, profile)
        session = active_session()
        if session is not None:
            session.profile = profile
            session.forget_scene()
        self.report({"INFO"}, f"Performer profile {profile.name!r} ({profile.height:.2f} m)")
        return {"FINISHED"}


class LUCY_OT_live_save_profile(_FileBrowser, bpy.types.Operator):
    """Save the performer profile in use (the live session's, else the one kept in the
    .blend) as JSON, to reuse it in another file, a bake on the command line or a bridge"""

    bl_idname = "lucy.live_save_profile"
    bl_label = "Save Profile"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return _profile_for(context) is not None

    def default_name(self, context) -> str:
        return bpy.path.ensure_ext(_profile_for(context).name or "performer", ".json")

    @reports_errors
    def execute(self, context):
        profile = _profile_for(context)
        if profile is None:
            raise OperatorError(NO_PROFILE)
        path = bpy.path.abspath(self.filepath)
        try:
            profile.save(path)
        except OSError as error:  # "<path>: Permission denied", not "[Errno 13] ...: <path>"
            raise OperatorError(f"{path}: {error.strerror or error}") from error
        self.report({"INFO"}, f"Performer profile {profile.name!r} saved to {path}")
        return {"FINISHED"}


class LUCY_OT_camera_preset_save(_FileBrowser, bpy.types.Operator):
    """Save the studio camera's calibration (lens tables, mount, nodal shift) as JSON"""

    bl_idname = "lucy.camera_preset_save"
    bl_label = "Save Camera Preset"

    def default_name(self, context) -> str:
        return "studio-camera.json"

    @reports_errors
    def execute(self, context):
        from ..blender.live_settings import save_lens_preset

        path = save_lens_preset(context.scene.lucy.live, self.filepath)
        self.report({"INFO"}, f"Camera preset saved to {path}")
        return {"FINISHED"}


class LUCY_OT_camera_preset_load(_FileBrowser, bpy.types.Operator):
    """Load a studio camera calibration preset (JSON)"""

    bl_idname = "lucy.camera_preset_load"
    bl_label = "Load Camera Preset"
    bl_options = {"REGISTER", "UNDO"}

    @reports_errors
    def execute(self, context):
        from ..blender.live_session import active_session
        from ..blender.live_settings import lens_from_settings, load_lens_preset

        live = context.scene.lucy.live
        load_lens_preset(live, self.filepath)
        session = active_session()
        if session is not None:
            session.lens = lens_from_settings(live)
        self.report({"INFO"}, "Camera preset loaded")
        return {"FINISHED"}


class LUCY_OT_live_performer_add(bpy.types.Operator):
    """Bind one more performer of the bridge's stream to an armature"""

    bl_idname = "lucy.live_performer_add"
    bl_label = "Add Performer"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        live = context.scene.lucy.live
        used = {live.performer, *(item.performer for item in live.performers)}
        item = live.performers.add()
        item.performer = next(p for p in range(255) if p not in used)
        live.performer_index = len(live.performers) - 1
        return {"FINISHED"}


class LUCY_OT_live_performer_remove(bpy.types.Operator):
    """Remove the selected performer binding"""

    bl_idname = "lucy.live_performer_remove"
    bl_label = "Remove Performer"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return len(context.scene.lucy.live.performers) > 0

    def execute(self, context):
        live = context.scene.lucy.live
        live.performers.remove(live.performer_index)
        live.performer_index = max(0, min(live.performer_index, len(live.performers) - 1))
        return {"FINISHED"}


class LUCY_OT_live_performers_save(_FileBrowser, bpy.types.Operator):
    """Save which performer drives which rig as a JSON preset"""

    bl_idname = "lucy.live_performers_save"
    bl_label = "Save Performers Preset"

    def default_name(self, context) -> str:
        return "performers.json"

    @reports_errors
    def execute(self, context):
        from ..blender.live_settings import save_bindings_preset

        path = save_bindings_preset(context.scene.lucy.live, self.filepath)
        self.report({"INFO"}, f"Performers preset saved to {path}")
        return {"FINISHED"}


class LUCY_OT_live_performers_load(_FileBrowser, bpy.types.Operator):
    """Load a performers preset (which performer drives which rig; JSON)"""

    bl_idname = "lucy.live_performers_load"
    bl_label = "Load Performers Preset"
    bl_options = {"REGISTER", "UNDO"}

    @reports_errors
    def execute(self, context):
        from ..blender.live_settings import load_bindings_preset

        bindings = load_bindings_preset(context.scene, self.filepath)
        self.report({"INFO"}, f"Performers preset loaded: {len(bindings)} bound")
        return {"FINISHED"}


def _armature(context) -> bpy.types.Object | None:
    obj = context.object
    return obj if obj is not None and obj.type == "ARMATURE" else None


class LUCY_OT_detect_bone_map(bpy.types.Operator):
    """Detect which bone plays which role from the bone names and the hierarchy"""

    bl_idname = "lucy.detect_bone_map"
    bl_label = "Detect Bone Map"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None

    @reports_errors
    def execute(self, context):
        from ..commands import detect_bone_map

        detect_bone_map(_armature(context), _reporter(self))
        return {"FINISHED"}


class LUCY_OT_save_bone_map(_FileBrowser, bpy.types.Operator):
    """Save the armature's bone map as a JSON preset"""

    bl_idname = "lucy.save_bone_map"
    bl_label = "Save Bone Map Preset"

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None

    def default_name(self, context) -> str:
        return f"{_armature(context).name}_bone_map.json"

    @reports_errors
    def execute(self, context):
        from ..commands import save_bone_map

        save_bone_map(_armature(context), self.filepath, _reporter(self))
        return {"FINISHED"}


class LUCY_OT_load_bone_map(_FileBrowser, bpy.types.Operator):
    """Load a bone-map preset (JSON) onto the armature"""

    bl_idname = "lucy.load_bone_map"
    bl_label = "Load Bone Map Preset"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None

    @reports_errors
    def execute(self, context):
        from ..commands import load_bone_map

        load_bone_map(_armature(context), self.filepath, _reporter(self))
        return {"FINISHED"}


class LUCY_OT_place_landmarks(bpy.types.Operator):
    """Place the landmark empties (LM-*) the armature lacks from its mapped bones and mesh"""

    bl_idname = "lucy.place_landmarks"
    bl_label = "Place Landmarks"
    bl_options = {"REGISTER", "UNDO"}

    replace: bpy.props.BoolProperty(
        name="Replace", description="Replace the landmarks already there too"
    )

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT" and _armature(context) is not None

    @reports_errors
    def execute(self, context):
        from ..commands import place_landmarks

        place_landmarks(_armature(context), self.replace, _reporter(self))
        return {"FINISHED"}


# -- correspondence tables -------------------------------------------------------------


def _table_context(context):
    """(armature object, selected table name) or (None, None)."""
    rig = _rig_for(context)
    return (rig, rig.data.lucy.table) if rig is not None else (None, None)


def _profile_for(context):
    """The performer profile in use: the live session's, else the one kept in the .blend."""
    from ..blender.live_session import active_session
    from ..blender.live_settings import stored_profile

    session = active_session()
    if session is not None and session.profile is not None:
        return session.profile
    return stored_profile(context.scene.lucy.live)


class LUCY_OT_table_row_add(bpy.types.Operator):
    """Add a row to the selected correspondence table"""

    bl_idname = "lucy.table_row_add"
    bl_label = "Add Row"
    bl_options = {"REGISTER", "UNDO"}

    name: bpy.props.StringProperty(name="Name", default="user:row")
    performer: bpy.props.FloatProperty(name="Performer")
    character: bpy.props.FloatProperty(name="Character")

    @classmethod
    def poll(cls, context):
        from ..blender.tables_editor import has_tables

        rig = _rig_for(context)
        return rig is not None and has_tables(rig)

    def execute(self, context):
        from ..blender.tables_editor import add_row
        from ..core.tables import Row

        rig, table = _table_context(context)
        index = add_row(rig, table, Row(self.name, self.performer, self.character))
        rig.data.lucy.tables[table].row_index = index
        return {"FINISHED"}


class LUCY_OT_table_row_remove(bpy.types.Operator):
    """Remove the active row of the selected table"""

    bl_idname = "lucy.table_row_remove"
    bl_label = "Remove Row"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        rig = _rig_for(context)
        group = rig.data.lucy.tables.get(rig.data.lucy.table) if rig else None
        return group is not None and len(group.rows) > 0

    def execute(self, context):
        from ..blender.tables_editor import remove_row

        rig, table = _table_context(context)
        group = rig.data.lucy.tables[table]
        remove_row(rig, table, group.row_index)
        group.row_index = min(group.row_index, len(group.rows) - 1)
        return {"FINISHED"}


class LUCY_OT_table_row_move(bpy.types.Operator):
    """Move the active row up or down"""

    bl_idname = "lucy.table_row_move"
    bl_label = "Move Row"
    bl_options = {"REGISTER", "UNDO"}

    direction: bpy.props.EnumProperty(items=(("UP", "Up", ""), ("DOWN", "Down", "")))

    @classmethod
    def poll(cls, context):
        return LUCY_OT_table_row_remove.poll(context)

    def execute(self, context):
        from ..blender.tables_editor import move_row

        rig, table = _table_context(context)
        group = rig.data.lucy.tables[table]
        step = -1 if self.direction == "UP" else 1
        group.row_index = move_row(rig, table, group.row_index, step)
        return {"FINISHED"}


class LUCY_OT_tables_reset(bpy.types.Operator):
    """Reset every table to the defaults from the performer profile and the landmarks"""

    bl_idname = "lucy.tables_reset"
    bl_label = "Reset to Defaults"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _rig_for(context) is not None

    @reports_errors
    def execute(self, context):
        from ..blender.character import character_from_armature
        from ..blender.tables_editor import store_tables
        from ..core.reference_pose import reference_pose
        from ..core.retarget import default_tables_for

        rig = _rig_for(context)
        profile = _profile_for(context)
        if profile is None:
            raise OperatorError(NO_PROFILE)
        character = reference_pose(character_from_armature(rig)).character
        store_tables(rig, default_tables_for(profile, character))
        self.report({"INFO"}, f"Tables reset for {profile.name!r} on {rig.name!r}")
        return {"FINISHED"}


class LUCY_OT_tables_save(_FileBrowser, bpy.types.Operator):
    """Save the tables in use as a JSON preset"""

    bl_idname = "lucy.tables_save"
    bl_label = "Save Tables Preset"

    @classmethod
    def poll(cls, context):
        return _rig_for(context) is not None

    def default_name(self, context) -> str:
        return f"{_rig_for(context).name}_tables.json"

    @reports_errors
    def execute(self, context):
        from ..blender.tables_editor import tables_from_armature

        tables = tables_from_armature(_rig_for(context))
        if tables is None:
            raise OperatorError("no edited tables yet: Reset to Defaults first")
        tables.save(bpy.path.abspath(self.filepath))
        self.report({"INFO"}, f"Tables saved to {self.filepath}")
        return {"FINISHED"}


class LUCY_OT_tables_load(_FileBrowser, bpy.types.Operator):
    """Load a tables preset (JSON) onto the rig"""

    bl_idname = "lucy.tables_load"
    bl_label = "Load Tables Preset"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _rig_for(context) is not None

    @reports_errors
    def execute(self, context):
        from ..blender.tables_editor import store_tables
        from ..core.tables import CorrespondenceTables

        tables = CorrespondenceTables.load(bpy.path.abspath(self.filepath))
        store_tables(_rig_for(context), tables)
        return {"FINISHED"}


class LUCY_OT_table_capture_row(bpy.types.Operator):
    """The performer holds a pose meaning a landmark: add it as a row to that extremity's
    three tables (live session needed)"""

    bl_idname = "lucy.table_capture_row"
    bl_label = "Capture Row"
    bl_options = {"REGISTER", "UNDO"}

    extremity: bpy.props.EnumProperty(
        name="Extremity",
        items=[(e, e, "") for e in ("hand.L", "hand.R", "foot.L", "foot.R", "head")],
    )
    landmark: bpy.props.EnumProperty(
        name="Landmark", items=[(name, name, "") for name in LANDMARK_NAMES]
    )
    row_name: bpy.props.StringProperty(
        name="Row Name", description="Empty: the landmark's name; or user:<name>"
    )

    @classmethod
    def poll(cls, context):
        from ..blender.live_session import active_session

        session = active_session()
        return session is not None and session.profile is not None and _rig_for(context)

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    @reports_errors
    def execute(self, context):
        from ..blender.live_session import active_session
        from ..blender.tables_editor import capture_rows

        session = active_session()
        rig = _rig_for(context)
        samples = session.current_samples()
        if samples is None:
            raise OperatorError("no live frame to capture: is the bridge streaming?")
        changed = capture_rows(
            rig,
            session.retargeter(),
            samples,
            self.extremity,
            self.landmark,
            self.row_name or self.landmark,
        )
        self.report(
            {"INFO"}, f"Captured {self.row_name or self.landmark} into {', '.join(changed)}"
        )
        return {"FINISHED"}


# -- calibration ---------------------------------------------------------------------------


def _live_session():
    from ..blender.live_session import active_session

    return active_session()


class LUCY_OT_calibrate_start(bpy.types.Operator):
    """Calibrate the performer on the live stream: each pose is captured when held still"""

    bl_idname = "lucy.calibrate_start"
    bl_label = "Calibrate Performer"

    @classmethod
    def poll(cls, context):
        session = _live_session()
        return session is not None and session.calibration is None

    @reports_errors
    def execute(self, context):
        live = context.scene.lucy.live
        wizard = _live_session().start_calibration(
            live.calibration_height,
            live.calibration_countdown,
            live.calibration_hold,
            performer=live.calibration_performer,
        )
        self.report({"INFO"}, f"Calibration: {wizard.session.current.instruction}")
        return {"FINISHED"}


class LUCY_OT_calibrate_redo(bpy.types.Operator):
    """Perform a calibration step again (and the steps after it)"""

    bl_idname = "lucy.calibrate_redo"
    bl_label = "Redo Step"

    step: bpy.props.StringProperty(name="Step", description="Empty: the last captured step")

    @classmethod
    def poll(cls, context):
        session = _live_session()
        return session is not None and session.calibration is not None

    @reports_errors
    def execute(self, context):
        _live_session().redo_calibration_step(self.step or None)
        return {"FINISHED"}


class LUCY_OT_calibrate_cancel(bpy.types.Operator):
    """Stop the calibration (the profile in use stays)"""

    bl_idname = "lucy.calibrate_cancel"
    bl_label = "Cancel Calibration"

    @classmethod
    def poll(cls, context):
        return LUCY_OT_calibrate_redo.poll(context)

    def execute(self, context):
        _live_session().cancel_calibration()
        return {"FINISHED"}


CLASSES = (
    LUCY_OT_build_rig,
    LUCY_OT_setup_render,
    LUCY_OT_bake_take,
    LUCY_OT_live_start,
    LUCY_OT_live_stop,
    LUCY_OT_live_record,
    LUCY_OT_live_load_profile,
    LUCY_OT_live_save_profile,
    LUCY_OT_live_performer_add,
    LUCY_OT_live_performer_remove,
    LUCY_OT_live_performers_save,
    LUCY_OT_live_performers_load,
    LUCY_OT_camera_preset_save,
    LUCY_OT_camera_preset_load,
    LUCY_OT_detect_bone_map,
    LUCY_OT_save_bone_map,
    LUCY_OT_load_bone_map,
    LUCY_OT_place_landmarks,
    LUCY_OT_table_row_add,
    LUCY_OT_table_row_remove,
    LUCY_OT_table_row_move,
    LUCY_OT_tables_reset,
    LUCY_OT_tables_save,
    LUCY_OT_tables_load,
    LUCY_OT_table_capture_row,
    LUCY_OT_calibrate_start,
    LUCY_OT_calibrate_redo,
    LUCY_OT_calibrate_cancel,
)
