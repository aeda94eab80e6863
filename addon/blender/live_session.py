"""The Blender side of a live session: frames from the bridge drive the rig and the camera.

:class:`LiveSession` owns a :class:`~..live.LiveReceiver` (the UDP thread, which never
touches bpy) and, on the main thread, :meth:`LiveSession.tick`: take the frame for "now
minus delay" (separate delays for the body, the camera pose and the lens, in frames at
the scene's rate), solve it with the core's one-frame path on the current tables and
performer profile, turn the pose into pose-bone channels exactly as the bake does
(:mod:`..core.rig_channels`: one plan, the bake's batch path and this one-frame path,
held equal by a test, so the baked action plays back what was shown live), write them
with ``foreach_set`` + ``update_tag()`` and move the studio camera from FreeD through the
lens tables.

The session keeps the lifecycle (the receiver and the bridge's status listener, the tick,
the table sync) and hands the rest to its own objects: the rig's preparation
(:mod:`.rig_preparation`, as the bake prepares it), the recording and its bake
(:mod:`.live_recording`), the calibration wizard (:mod:`.live_calibration`) and the
studio camera (:mod:`.live_camera`); the three delays' rule is :mod:`..core.delays`.

Objects are held by name and looked up on every tick, so undo and file loads (which
invalidate Python references) never leave the session holding a dead object. ``tick``
never raises: errors go to :attr:`LiveSession.status`. ``bpy.app.timers`` calls
:func:`timer_tick` in a desktop Blender; headless ``bpy`` never runs timers, so the
``lucy live`` command and the tests call :meth:`LiveSession.tick` directly.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core.delays import LiveDelays
from ..core.lens import LensCalibration
from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..core.retarget import CharacterPose, Retargeter
from ..core.rig_channels import channels_one
from ..core.tables import TABLE_NAMES, CorrespondenceTables
from ..live import BridgeStatusListener, LiveReceiver
from .bake import BakeOptions, BakeResult
from .live_calibration import CalibrationWizard
from .live_camera import LiveStudioCamera
from .live_recording import LiveRecording, bake_recording, start_recording
from .report import Report
from .rig_pose import apply_pose
from .rig_preparation import (
    PreparedRig,
    Solver,
    prepare_rig,
    set_ik_fk_switches,
    use_quaternion_rotation,
)
from .tables_editor import tables_from_armature


@dataclass
class LiveStatus:
    """What the panel shows: the last tick's outcome and counts."""

    state: str = "stopped"  # stopped, waiting, live, error
    message: str = ""
    ticks: int = 0
    applied: int = 0
    last_error: str = ""


def frame_seconds(scene: bpy.types.Scene) -> float:
    """Seconds one frame lasts at the scene's rate (the delays' unit)."""
    return scene.render.fps_base / scene.render.fps


class LiveSession:
    """One live session (see the module docstring). Units: seconds, metres."""

    def __init__(
        self,
        rig_name: str,
        profile: PerformerProfile | None = None,
        *,
        port: int = 47474,
        address: str = "127.0.0.1",
        multicast_group: str | None = None,
        tables: CorrespondenceTables | None = None,
        method: RetargetMethod | str = RetargetMethod.TABLES,
        target: DriveTarget | str = DriveTarget.IK,
        delays: LiveDelays | None = None,
        lens: LensCalibration | None = None,
        drive_camera: bool = True,
        camera_name: str | None = None,
    ) -> None:
        self.rig_name = rig_name
        self.profile = profile
        self.method = RetargetMethod(method)
        self.target = DriveTarget(target)
        self.delays = delays or LiveDelays()
        self.drive_camera = drive_camera
        self.camera = LiveStudioCamera(lens or LensCalibration(), camera_name)
        self.receiver = LiveReceiver(port, address=address, multicast_group=multicast_group)
        self.bridge_status: BridgeStatusListener | None = None
        self.calibration: CalibrationWizard | None = None
        self.last_calibration_message = ""
        self.recording: LiveRecording | None = None  # the last one started (its times kept)
        self.status = LiveStatus()
        # Seconds each stage of the last applied tick took (align, solve,
        # channels_and_write, camera): for the benchmark and for "where does time go".
        self.stage_s: dict[str, float] = {}
        self._tables = tables
        self._prepared: PreparedRig | None = None  # for the rig named rig_name, once read
        self._previous_rotation: np.ndarray | None = None  # the last tick's, for signs
        self._tables_revision = -1

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> LiveSession:
        """Bind the frame port (``LiveReceiverError`` if it cannot) and, to learn the
        bridge's devices and virtual performers' profiles, the status port next to it."""
        self.receiver.start()
        self.status.state = "waiting"
        self.status.message = f"listening on {self.receiver.port}"
        try:
            self.bridge_status = BridgeStatusListener(
                self.receiver.port + 1, self.receiver.address
            ).start()
        except OSError as error:  # frames still work; only the bridge's status is missed
            self.bridge_status = None
            self.status.message += f" (no bridge status: {error})"
        return self

    def stop(self) -> None:
        """Close the sockets, join the threads, close any recording (idempotent)."""
        self.receiver.stop()
        if self.bridge_status is not None:
            self.bridge_status.stop()
            self.bridge_status = None
        self.status.state = "stopped"

    def forget_scene(self) -> None:
        """After undo or a file load: read the rig afresh on the next tick (by name; Python
        references to the old file's data are dead)."""
        self._prepared = None
        self._tables_revision = -1

    @property
    def lens(self) -> LensCalibration:
        """The studio camera's lens calibration (a new one applies from the next tick)."""
        return self.camera.lens

    @lens.setter
    def lens(self, lens: LensCalibration) -> None:
        self.camera.lens = lens

    # -- recording (:mod:`.live_recording`) --------------------------------------------
    def start_recording(self, path) -> None:
        """Record every received frame to the take ``path`` (crash-safe, on the receiver's
        thread), with a header that lets ``lucy bake`` reproduce this session: the
        performer profile (when known) and the lens calibration.

        The take starts like a take: at the first tick whose body frame lies inside the
        recording, the solver's filters and planted feet start afresh, and from then on
        the capture time of every pose shown is noted (:attr:`recorded_times_s`), so that
        :meth:`stop_recording_and_bake` keys the very poses that were shown live."""
        frame_s = frame_seconds(bpy.context.scene)
        self.recording = start_recording(
            self.receiver, path, self.profile, self.lens, self.delays, frame_s
        )

    @property
    def recorded_times_s(self) -> list[float]:
        """Capture times (s) of the poses shown from the last recording, in order."""
        return self.recording.shown_times_s if self.recording is not None else []

    def recording_elapsed_s(self) -> float:
        """Seconds since recording started (0 when not recording)."""
        if not self.receiver.recording or self.recording is None:
            return 0.0
        return self.recording.elapsed_s()

    def stop_recording_and_bake(
        self, scene: bpy.types.Scene, progress=None, report: Report | None = None
    ) -> BakeResult:
        """Stop recording and bake the take onto the rig with this session's profile,
        tables, method, target and delays, keyed at the capture times shown live."""
        options = BakeOptions(
            method=self.method,
            target=self.target,
            tables=self.tables,
            profile=self.profile,
            delays=self.delays,
        )
        callbacks = {k: v for k, v in (("progress", progress), ("report", report)) if v}
        return bake_recording(
            self.receiver, self.recording, self.rig_name, scene, options, **callbacks
        )

    # -- calibration (:mod:`.live_calibration`) ----------------------------------------
    def start_calibration(
        self, height_guess_m: float = 1.70, countdown_s: float = 3.0, hold_s: float = 1.0
    ) -> CalibrationWizard:
        """Begin the guided calibration: the steps of :data:`..core.calibration.STEPS`,
        each captured automatically when the performer holds still for ``hold_s`` seconds;
        when the last is captured the new profile drives the character at once."""
        self.calibration = CalibrationWizard.begin(height_guess_m, countdown_s, hold_s)
        return self.calibration

    def redo_calibration_step(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        if self.calibration is None:
            raise ValueError("no calibration under way: start one first")
        self.calibration.redo(name)

    def cancel_calibration(self) -> None:
        self.calibration = None

    def _calibrate(self, scene: bpy.types.Scene) -> None:
        """Feed the calibration the newest body frame; on its last step, the new profile
        drives the character (kept in the .blend too) and the wizard closes."""
        wizard = self.calibration
        profile = wizard.feed_newest(self.receiver)
        if profile is None:
            return
        self.profile = profile
        self.forget_scene()  # the solver is rebuilt on the new profile
        scene.lucy.live.profile_json = json.dumps(profile.to_dict(), sort_keys=True)
        self.calibration = None
        self.last_calibration_message = wizard.message

    # -- tables ------------------------------------------------------------------------
    @property
    def _solver(self) -> Solver | None:
        return self._prepared.solver if self._prepared is not None else None

    @property
    def tables(self) -> CorrespondenceTables | None:
        solver = self._solver
        return solver.tables if isinstance(solver, Retargeter) else self._tables

    @tables.setter
    def tables(self, tables: CorrespondenceTables) -> None:
        """Edited tables apply from the next tick on."""
        self._tables = tables
        if isinstance(self._solver, Retargeter):
            self._solver.tables = tables

    def _sync_tables(self, arm_obj: bpy.types.Object) -> None:
        """The animator edited the tables on the rig: this very frame uses them."""
        revision = arm_obj.data.lucy.tables_revision
        if revision != self._tables_revision:
            self._tables_revision = revision
            edited = tables_from_armature(arm_obj)
            if edited is not None:
                self.tables = edited

    def current_samples(self, scene: bpy.types.Scene | None = None):
        """The body's sensor samples (N = 1) shown now (now minus the body delay), or
        None before the first frame: what a captured table row takes."""
        body_s, _camera_s, _lens_s = self.delays.behind_now_s(
            frame_seconds(scene or bpy.context.scene)
        )
        receiver = self.receiver
        sample = receiver.sample_at(receiver.capture_time_for(body_s))
        return None if sample is None else sample.to_sensor_samples()

    def retargeter(self) -> Retargeter:
        """The session's correspondence-table solver (for capturing rows)."""
        if not isinstance(self._solver, Retargeter):
            raise ValueError("rows are captured with the correspondence-tables method, live")
        return self._solver

    def live_table_value(self, table: str) -> tuple[float, float] | None:
        """(performer value, character value) on ``table`` now, for the panel's curve."""
        solver = self._solver
        samples = self.current_samples() if isinstance(solver, Retargeter) else None
        if samples is None:
            return None
        performer = solver.performer_values(samples)[0]  # (5, 3)
        character = solver.tables.evaluate(performer)
        index = TABLE_NAMES.index(table)
        return float(performer.reshape(-1)[index]), float(character.reshape(-1)[index])

    def replaced_readings(self) -> dict[str, int]:
        """Sensor readings the solver did not use, by reason (flagged invalid, non-finite,
        no direction): each was replaced by the last good one (see ``HoldLastValid``)."""
        return dict(self._solver.state.hold.replaced) if self._solver is not None else {}

    # -- per tick ----------------------------------------------------------------------
    def _profile_from_bridge(self) -> PerformerProfile | None:
        """The first virtual performer's profile the bridge announces, if any."""
        if self.bridge_status is None:
            return None
        for calibration in self.bridge_status.performer_profiles().values():
            if calibration:
                return PerformerProfile.from_dict(calibration)
        return None

    def _prepare(self, arm_obj: bpy.types.Object) -> None:
        """Solver and channel plan for ``arm_obj`` (again after a file load), prepared as
        the bake prepares them, and the rig set to be driven (IK/FK switches, rotation
        modes)."""
        prepared = prepare_rig(arm_obj, self.profile, self._tables, self.method, self.target)
        self._prepared = prepared
        self._previous_rotation = None
        set_ik_fk_switches(arm_obj, prepared.rig)
        use_quaternion_rotation(arm_obj)

    def tick(self, scene: bpy.types.Scene | None = None, now_ns: int | None = None) -> bool:
        """Apply the frame for "now minus delay" to the rig and the camera. Returns whether
        a pose was applied. Never raises (errors go to :attr:`status`)."""
        self.status.ticks += 1
        try:
            return self._tick(scene or bpy.context.scene, now_ns)
        except Exception as error:  # the tick must never take Blender's timer down
            self.status.state = "error"
            self.status.last_error = f"{type(error).__name__}: {error}"
            self.status.message = self.status.last_error
            return False

    def _ready_rig(self, scene: bpy.types.Scene) -> bpy.types.Object | None:
        """Stage one of a tick: the armature (by name), the calibration fed, a profile,
        the rig prepared and the tables in sync; None (and the status says why) when the
        session cannot drive yet."""
        arm_obj = bpy.data.objects.get(self.rig_name)
        if arm_obj is None or arm_obj.type != "ARMATURE":
            self.status.state = "error"
            self.status.message = f"no armature named {self.rig_name!r} in this file"
            return None
        if self.calibration is not None:
            self._calibrate(scene)
        if self.profile is None:
            self.profile = self._profile_from_bridge()
            if self.profile is None:
                self.status.state = "waiting"
                self.status.message = (
                    "no performer profile: calibrate, load one, or stream a virtual performer"
                )
                return None
        if self._prepared is None or self._prepared.rig.arm_name != arm_obj.name:
            self._prepare(arm_obj)
        self._sync_tables(arm_obj)
        return arm_obj

    def _tick(self, scene: bpy.types.Scene, now_ns: int | None) -> bool:
        arm_obj = self._ready_rig(scene)
        if arm_obj is None:
            return False
        frame_s = frame_seconds(scene)
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        receiver = self.receiver
        started = time.perf_counter()
        body_s, _camera_s, _lens_s = self.delays.behind_now_s(frame_s)
        body_time = receiver.capture_time_for(body_s, now_ns)
        sample = receiver.sample_at(body_time)
        if sample is None:
            self.status.state = "waiting"
            self.status.message = "no frames yet"
            return False
        solver = self._prepared.solver
        recording = self.recording
        if receiver.recording and recording is not None and recording.note_shown(body_time):
            # The take's first pose: it starts like a take (filters, planted feet afresh).
            solver.reset()
            self._previous_rotation = None
        clock = time.perf_counter
        aligned = clock()
        pose = solver.solve(sample.to_sensor_samples())
        solved = clock()
        self.write_pose(arm_obj, pose)
        written = clock()
        if self.drive_camera:
            self.camera.drive(scene, receiver, self.delays, frame_s, now_ns)
        self.stage_s = {
            "align": aligned - started,
            "solve": solved - aligned,
            "channels_and_write": written - solved,
            "camera": clock() - written,
        }
        receiver.note_applied()
        self.status.applied += 1
        self.status.state = "live"
        self.status.message = ""
        return True

    def write_pose(self, arm_obj: bpy.types.Object, pose: CharacterPose) -> None:
        """One solved frame into the rig, converted with the plan the bake converts with
        (:mod:`..core.rig_channels`), signs continuous with the previous tick's."""
        plan = self._prepared.channel_plan
        rotation, location = channels_one(plan, pose, self._previous_rotation)
        self._previous_rotation = rotation
        apply_pose(arm_obj, plan.rotated, rotation=rotation[0])
        apply_pose(arm_obj, plan.located, location=location[0])


_ACTIVE: list[LiveSession] = []
_REDRAW_EVERY_S = 0.25  # panels redraw a few times a second, not on every frame
_last_redraw = [0.0]


def active_session() -> LiveSession | None:
    return _ACTIVE[0] if _ACTIVE else None


def start_session(session: LiveSession) -> LiveSession:
    """Make ``session`` the one live session (stopping any other) and register the timer."""
    stop_session()
    _ACTIVE.append(session.start())
    if not bpy.app.timers.is_registered(timer_tick):
        bpy.app.timers.register(timer_tick, first_interval=0.0, persistent=True)
    return session


def stop_session() -> None:
    """Stop the live session, if any, and unregister the timer (disabling the add-on
    calls this: the socket closes and the thread is joined)."""
    while _ACTIVE:
        _ACTIVE.pop().stop()
    if bpy.app.timers.is_registered(timer_tick):
        bpy.app.timers.unregister(timer_tick)


def timer_tick() -> float | None:
    """The ``bpy.app.timers`` function: one tick at the scene's frame rate, and the Lucy
    panels redrawn a few times a second. A plain function: tests call it directly."""
    session = active_session()
    if session is None:
        return None
    scene = bpy.context.scene
    session.tick(scene)
    now = time.monotonic()
    if now - _last_redraw[0] >= _REDRAW_EVERY_S:
        _last_redraw[0] = now
        _redraw_sidebars()
    return scene.render.fps_base / scene.render.fps


def _redraw_sidebars() -> None:
    window_manager = bpy.context.window_manager
    for window in window_manager.windows if window_manager else ():
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                for region in area.regions:
                    if region.type == "UI":
                        region.tag_redraw()


@persistent
def after_load_or_undo(*_args) -> None:
    """Persistent ``load_post``/``undo_post``/``redo_post`` handler: the running session
    (which survives a file load) reads the rig afresh by name."""
    session = active_session()
    if session is not None:
        session.forget_scene()


_HANDLER_LISTS = ("load_post", "undo_post", "redo_post")


def register_handlers() -> None:
    for name in _HANDLER_LISTS:
        handlers = getattr(bpy.app.handlers, name)
        if after_load_or_undo not in handlers:
            handlers.append(after_load_or_undo)


def unregister_handlers() -> None:
    for name in _HANDLER_LISTS:
        handlers = getattr(bpy.app.handlers, name)
        while after_load_or_undo in handlers:
            handlers.remove(after_load_or_undo)
