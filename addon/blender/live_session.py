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

Objects are held by name and looked up on every tick, so undo and file loads (which
invalidate Python references) never leave the session holding a dead object. ``tick``
never raises: errors go to :attr:`LiveSession.status`. ``bpy.app.timers`` calls
:func:`timer_tick` in a desktop Blender; headless ``bpy`` never runs timers, so the
``lucy live`` command and the tests call :meth:`LiveSession.tick` directly.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..bake import IK_FK_PROPERTY
from ..core.calibration import CalibrationSession, SessionStatus
from ..core.lens import LensCalibration
from ..core.profile import PerformerProfile
from ..core.reference_pose import reference_pose
from ..core.retarget import NaiveRetargeter, Retargeter
from ..core.rig_channels import LIMB_CHAINS, build_channel_plan, channels_one
from ..core.tables import CorrespondenceTables
from ..live import BridgeStatusListener, LiveReceiver, interpolate_frames
from .camera_bake import STUDIO_CAMERA_NAME, studio_camera
from .character import character_from_armature
from .rig_pose import apply_pose, rig_arrays
from .tables_editor import tables_from_armature


@dataclass
class LiveDelays:
    """How far behind "now" each stream is taken, in frames at the scene's rate
    (fractional allowed): video, tracking and lens data arrive with different latencies."""

    body_frames: float = 2.0
    camera_frames: float = 2.0
    lens_frames: float = 2.0


@dataclass
class LiveStatus:
    """What the panel shows: the last tick's outcome and counts."""

    state: str = "stopped"  # stopped, waiting, live, error
    message: str = ""
    ticks: int = 0
    applied: int = 0
    last_error: str = ""


@dataclass
class CalibrationWizard:
    """The guided calibration on the live stream: the core's session (steps, hold
    detection, the profile), a countdown before each step (seconds, the performer gets
    into the pose), and the last status for the panel."""

    session: CalibrationSession
    countdown_s: float = 3.0
    countdown_until: float = 0.0  # time.monotonic() seconds
    status: SessionStatus | None = None
    message: str = ""
    last_sequence: int | None = None  # the last frame fed

    def countdown_left(self) -> float:
        return max(0.0, self.countdown_until - time.monotonic())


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
        method: str = "tables",
        target: str = "ik",
        delays: LiveDelays | None = None,
        lens: LensCalibration | None = None,
        drive_camera: bool = True,
        camera_name: str | None = None,
    ) -> None:
        self.rig_name = rig_name
        self.profile = profile
        self.method = method
        self.target = target
        self.delays = delays or LiveDelays()
        self.lens = lens or LensCalibration()
        self.drive_camera = drive_camera
        self.camera_name = camera_name or STUDIO_CAMERA_NAME
        self.receiver = LiveReceiver(port, address=address, multicast_group=multicast_group)
        self.bridge_status: BridgeStatusListener | None = None
        self.calibration: CalibrationWizard | None = None
        self.last_calibration_message = ""
        self.status = LiveStatus()
        # Seconds each stage of the last applied tick took (align, solve,
        # channels_and_write, camera): for the benchmark and for "where does time go".
        self.stage_s: dict[str, float] = {}
        self._tables = tables
        self._solver = None
        self._prepared_for: str | None = None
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

    def start_recording(self, path) -> None:
        """Record every received frame to the take ``path`` (crash-safe, on the receiver's
        thread), with a header that lets ``lucy bake`` reproduce this session: the
        performer profile (when known) and the lens calibration.

        The take starts like a take: at the first tick whose body frame lies inside the
        recording, the solver's filters and planted feet start afresh, and from then on
        the capture time of every pose shown is noted (:attr:`recorded_times_s`), so that
        :meth:`stop_recording_and_bake` keys the very poses that were shown live."""
        performers = {"live": self.profile.to_dict()} if self.profile is not None else {}
        self.receiver.start_recording(
            path, header={"performers": performers, "lens": self.lens.to_json()}
        )
        self._recording_path = path
        # Frames captured from here on are in the take. The first pose noted must find its
        # bracketing frames in it: one frame's margin, plus how much earlier than the body
        # the camera or the lens is taken.
        scene = bpy.context.scene
        frame_s = scene.render.fps_base / scene.render.fps
        earlier = max(
            0.0,
            self.delays.camera_frames - self.delays.body_frames,
            self.delays.lens_frames - self.delays.body_frames,
        )
        margin_ns = 20_000_000 + int(earlier * frame_s * 1e9)
        self._recording_from_ns = self.receiver.capture_time_for(0.0) + margin_ns
        self.recorded_times_s: list[float] = []
        self._take_started = False
        self.recording_started = time.monotonic()

    def recording_elapsed_s(self) -> float:
        """Seconds since recording started (0 when not recording)."""
        return time.monotonic() - self.recording_started if self.receiver.recording else 0.0

    def stop_recording_and_bake(self, scene: bpy.types.Scene, progress=None, report=None):
        """Stop recording and bake the take onto the rig with this session's profile,
        tables, method, target and delays, keyed at the capture times shown live. Returns
        the bake's :class:`~..bake.BakeResult`."""
        from ..bake import BakeError, BakeOptions, bake_take

        summary = self.receiver.stop_recording()
        times = list(getattr(self, "recorded_times_s", []))
        if summary is None or len(times) < 2:
            raise BakeError("nothing recorded to bake: record for at least two live frames")
        arm_obj = bpy.data.objects.get(self.rig_name)
        if arm_obj is None:
            raise BakeError(f"no armature named {self.rig_name!r} to bake onto")
        frame_s = scene.render.fps_base / scene.render.fps
        options = BakeOptions(
            method=self.method,
            target=self.target,
            tables=self.tables,
            profile=self.profile,
            times_s=tuple(times),
            camera_offset_s=(self.delays.body_frames - self.delays.camera_frames) * frame_s,
            lens_offset_s=(self.delays.body_frames - self.delays.lens_frames) * frame_s,
        )
        kwargs = {k: v for k, v in (("progress", progress), ("report", report)) if v}
        return bake_take(summary.path, arm_obj, scene, options, **kwargs)

    def _profile_from_bridge(self) -> PerformerProfile | None:
        """The first virtual performer's profile the bridge announces, if any."""
        if self.bridge_status is None:
            return None
        for calibration in self.bridge_status.performer_profiles().values():
            if calibration:
                return PerformerProfile.from_dict(calibration)
        return None

    @property
    def tables(self) -> CorrespondenceTables | None:
        return self._solver.tables if isinstance(self._solver, Retargeter) else self._tables

    @tables.setter
    def tables(self, tables: CorrespondenceTables) -> None:
        """Edited tables apply from the next tick on."""
        self._tables = tables
        if isinstance(self._solver, Retargeter):
            self._solver.tables = tables

    # -- per tick ----------------------------------------------------------------------
    def _prepare(self, arm_obj: bpy.types.Object) -> None:
        """Solver and rig arrays for ``arm_obj`` (again after its rest pose changes)."""
        # As the bake does: solve on the character in the performer's reference pose; a
        # T- or A-pose rig's changes go back to its own rest through the channel plan.
        reference = reference_pose(character_from_armature(arm_obj))
        character = reference.character
        if self.method == "naive":
            self._solver = NaiveRetargeter(self.profile, character)
        else:
            self._solver = Retargeter(self.profile, character, self._tables)
        rig = rig_arrays(arm_obj)
        deform = {b.name for b in arm_obj.data.bones if b.use_deform}
        deform |= {character.bone_names[i] for i in character.roles.values()}
        self._channel_plan = build_channel_plan(
            character,
            rig.names,
            rig.rest,
            rig.parents,
            deform,
            self.target,
            turns=reference.turns if reference.turned else None,
        )
        self._previous_rotation = None
        self._prepared_for = arm_obj.name
        for control in LIMB_CHAINS:
            if control in arm_obj.pose.bones:
                arm_obj.pose.bones[control][IK_FK_PROPERTY] = 1.0 if self.target == "ik" else 0.0
        for pb in arm_obj.pose.bones:
            pb.rotation_mode = "QUATERNION"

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

    def start_calibration(
        self, height_guess_m: float = 1.70, countdown_s: float = 3.0, hold_s: float = 1.0
    ):
        """Begin the guided calibration: the steps of :data:`..core.calibration.STEPS`,
        each captured automatically when the performer holds still for ``hold_s`` seconds;
        when the last is captured the new profile drives the character at once."""
        self.calibration = CalibrationWizard(
            CalibrationSession(height_guess=height_guess_m, hold_s=hold_s), countdown_s
        )
        self.calibration.countdown_until = time.monotonic() + countdown_s
        return self.calibration

    def redo_calibration_step(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        if self.calibration is None:
            raise ValueError("no calibration under way: start one first")
        self.calibration.session.redo(name)
        self.calibration.countdown_until = time.monotonic() + self.calibration.countdown_s

    def cancel_calibration(self) -> None:
        self.calibration = None

    def _calibrate(self, scene: bpy.types.Scene, frame_s: float, now_ns: int) -> None:
        """Feed the calibration the body frame shown now (after the countdown)."""
        wizard = self.calibration
        if wizard.countdown_left() > 0.0:
            return
        # Every new frame once, as it arrived (not the tick's interpolation, which repeats
        # a frame when the tick outruns the stream): holds are timed on capture times.
        frame = self.receiver.newest()
        if frame is None or frame.sequence == wizard.last_sequence:
            return
        wizard.last_sequence = frame.sequence
        sample = interpolate_frames(frame, frame, 0.0, frame.capture_time_ns)
        samples = sample.to_sensor_samples()
        if not sample.strain_valid:  # no gauges (their zeros are no reading)
            samples = replace(samples, strain=np.zeros((1, 0)))
        status = wizard.session.feed(samples)
        wizard.status = status
        if status.rejected:
            wizard.message = f"that pose is not {status.step.name}: {status.step.instruction}"
        if status.captured:
            wizard.countdown_until = time.monotonic() + wizard.countdown_s
            wizard.message = f"captured {status.captured_step}"
        if wizard.session.done and status.captured:  # the last step: once, not every tick
            try:
                profile = wizard.session.profile(name="calibrated performer")
            except ValueError as error:  # CalibrationError names the step to redo
                wizard.message = f"{error}: redo that step"
                return
            self.profile = profile
            self.forget_scene()  # the solver is rebuilt on the new profile
            scene.lucy.live.profile_json = json.dumps(self.profile.to_dict(), sort_keys=True)
            wizard.message = f"calibrated: {self.profile.height:.2f} m"
            self.calibration = None
            self.last_calibration_message = wizard.message

    def current_samples(self, scene: bpy.types.Scene | None = None):
        """The body's sensor samples (N = 1) shown now (now minus the body delay), or
        None before the first frame: what a captured table row takes."""
        scene = scene or bpy.context.scene
        frame_s = scene.render.fps_base / scene.render.fps
        receiver = self.receiver
        sample = receiver.sample_at(receiver.capture_time_for(self.delays.body_frames * frame_s))
        return None if sample is None else sample.to_sensor_samples()

    def retargeter(self) -> Retargeter:
        """The session's correspondence-table solver (for capturing rows)."""
        if not isinstance(self._solver, Retargeter):
            raise ValueError("rows are captured with the correspondence-tables method, live")
        return self._solver

    def live_table_value(self, table: str) -> tuple[float, float] | None:
        """(performer value, character value) on ``table`` now, for the panel's curve."""
        samples = self.current_samples() if isinstance(self._solver, Retargeter) else None
        if samples is None:
            return None
        from ..core.tables import TABLE_NAMES

        performer = self._solver.performer_values(samples)[0]  # (5, 3)
        character = self._solver.tables.evaluate(performer)
        index = TABLE_NAMES.index(table)
        return float(performer.reshape(-1)[index]), float(character.reshape(-1)[index])

    def replaced_readings(self) -> dict[str, int]:
        """Sensor readings the solver did not use, by reason (flagged invalid, non-finite,
        no direction): each was replaced by the last good one (see ``HoldLastValid``)."""
        return dict(self._solver.state.hold.replaced) if self._solver is not None else {}

    def forget_scene(self) -> None:
        """After undo or a file load: read the rig afresh on the next tick (by name; Python
        references to the old file's data are dead)."""
        self._prepared_for = None
        self._solver = None
        self._tables_revision = -1

    def _tick(self, scene: bpy.types.Scene, now_ns: int | None) -> bool:
        arm_obj = bpy.data.objects.get(self.rig_name)
        if arm_obj is None or arm_obj.type != "ARMATURE":
            self.status.state = "error"
            self.status.message = f"no armature named {self.rig_name!r} in this file"
            return False
        if self.calibration is not None:
            frame_s = scene.render.fps_base / scene.render.fps
            self._calibrate(scene, frame_s, time.monotonic_ns() if now_ns is None else now_ns)
        if self.profile is None:
            self.profile = self._profile_from_bridge()
            if self.profile is None:
                self.status.state = "waiting"
                self.status.message = (
                    "no performer profile: calibrate, load one, or stream a virtual performer"
                )
                return False
        if self._prepared_for != arm_obj.name or self._solver is None:
            self._prepare(arm_obj)
        revision = arm_obj.data.lucy.tables_revision
        if revision != self._tables_revision:
            # The animator edited the tables: this very frame uses them.
            self._tables_revision = revision
            edited = tables_from_armature(arm_obj)
            if edited is not None:
                self.tables = edited
        frame_s = scene.render.fps_base / scene.render.fps
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        receiver = self.receiver
        started = time.perf_counter()
        body_time = receiver.capture_time_for(self.delays.body_frames * frame_s, now_ns)
        sample = receiver.sample_at(body_time)
        if sample is None:
            self.status.state = "waiting"
            self.status.message = "no frames yet"
            return False
        if self.receiver.recording and body_time >= self._recording_from_ns:
            if not self._take_started:
                self._take_started = True
                self._solver.reset()
                self._previous_rotation = None
            self.recorded_times_s.append(body_time / 1e9)
        clock = time.perf_counter
        aligned = clock()
        pose = self._solver.solve(sample.to_sensor_samples())
        solved = clock()
        self.write_pose(arm_obj, pose)
        written = clock()
        if self.drive_camera:
            self._drive_camera(scene, frame_s, now_ns)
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

    def write_pose(self, arm_obj: bpy.types.Object, pose) -> None:
        """One solved frame into the rig, converted with the plan the bake converts with
        (:mod:`..core.rig_channels`), signs continuous with the previous tick's."""
        plan = self._channel_plan
        rotation, location = channels_one(plan, pose, self._previous_rotation)
        self._previous_rotation = rotation
        apply_pose(arm_obj, plan.rotated, rotation=rotation[0])
        apply_pose(arm_obj, plan.located, location=location[0])

    def _drive_camera(self, scene, frame_s: float, now_ns: int) -> None:
        receiver = self.receiver
        delays = self.delays
        cam = receiver.camera_at(receiver.capture_time_for(delays.camera_frames * frame_s, now_ns))
        if cam is None:
            return
        lens_cam = cam
        if delays.lens_frames != delays.camera_frames:
            lens_cam = (
                receiver.camera_at(receiver.capture_time_for(delays.lens_frames * frame_s, now_ns))
                or cam
            )
        location, rotation, focal_length, focus = self.lens.camera_one(
            cam.pan, cam.tilt, cam.roll, cam.position, lens_cam.zoom, lens_cam.focus
        )
        camera = bpy.data.objects.get(self.camera_name)
        if camera is None or camera.type != "CAMERA" or scene.camera != camera:
            # Once (and again after undo or a file load): settings that never change per
            # frame, and the scene camera, whose change rebuilds the depsgraph relations.
            if camera is None or camera.type != "CAMERA":
                camera = studio_camera(scene)
                self.camera_name = camera.name
            camera.rotation_mode = "QUATERNION"
            camera.data.sensor_fit = "HORIZONTAL"
            camera.data.sensor_width = self.lens.sensor_width_mm
            camera.data.dof.use_dof = True
            scene.camera = camera
        camera.location = location
        camera.rotation_quaternion = rotation
        camera.data.lens = focal_length
        camera.data.dof.focus_distance = focus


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
