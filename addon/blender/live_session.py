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
from dataclasses import dataclass, field, replace

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ...common.body import POINT_COUNT
from ...common.timecode import FrameGrid, Rate, Timecode
from ..core.delays import LiveDelays
from ..core.lens import LensCalibration
from ..core.methods import DriveTarget, RetargetMethod
from ..core.profile import PerformerProfile
from ..core.retarget import CharacterPose, Retargeter
from ..core.tables import TABLE_NAMES, CorrespondenceTables
from ..live import BridgeStatusListener, LiveReceiver, on_air
from ..live.frame_lock import (
    MAX_CATCH_UP,
    MAX_REPLAY,
    FrameLock,
    FrameLockStats,
    GridEstimate,
    TickPlan,
)
from ..live.sample import DEFAULT_HORIZON_S
from ..program.control import ControlListener, ControlPublisher
from . import live_control
from .bake import BakeOptions, BakeResult
from .live_calibration import CalibrationWizard
from .live_camera import LiveStudioCamera
from .live_character import LiveCharacter
from .live_recording import LiveRecording, bake_recording, note_profile, start_recording
from .report import Report
from .rig_preparation import Solver

CLOCK_SKEW_WARN_MS = 1000.0  # a receiver this far from the bridge's clock is misaligned
LINK_CHECK_NS = 500_000_000  # the clock and the cast are looked at twice a second


@dataclass
class LiveStatus:
    """What the panel shows: the last tick's outcome and counts.

    ``locked``: the ticks follow the studio's frame clock (the stream carries timecode;
    ``timecode`` is the frame last shown, ``rate`` its rate); free: Blender's timer at the
    scene rate, capture times on this machine's clock. ``late``: ticks whose body frame had
    not arrived yet (the pose shown is held and the frame solved on the next tick, up to
    ``MAX_CATCH_UP`` frames in a row; then the newest frame is shown). ``clock_warning``: this
    machine's clock is more than a second from the bridge's. ``unknown_performers``:
    performer id -> frames received for ids the bridge's cast does not name (never
    applied); ``unbound_performers``: ids in the cast that drive no rig here.
    ``control``: the control channel's one line (:mod:`.live_control`).

    ``state`` is the on-air state (:mod:`..live.on_air`): ``live`` (the last tick applied
    a pose), ``holding`` (the last pose stays: the frames stopped, or every body point is
    stale or lost; nothing applied), ``no signal`` (no frame for ``lost_after_s``),
    ``waiting`` (no frame yet, no profile, no frame for this timecode yet), ``error`` or
    ``stopped``; :meth:`LiveSession.on_air_line` says it in one line with its times.
    ``settings_error``: a Live setting the session could not take (the value in use is
    kept); ``file_note``: a file was opened while this session ran, and what it kept.
    """

    state: str = "stopped"  # stopped, waiting, live, holding, no signal, error (on_air)
    message: str = ""
    ticks: int = 0
    applied: int = 0
    last_error: str = ""
    locked: bool = False
    timecode_frame: int | None = None  # the frame count last shown (locked)
    timecode_rate: Rate | None = None
    late: int = 0
    clock_warning: str = ""
    clock_offset_ms: float | None = None
    unknown_performers: dict[int, int] = field(default_factory=dict)
    unbound_performers: tuple[int, ...] = ()
    control: str = ""  # the control channel's line (a node's counts, a refused publish)
    settings_error: str = ""  # a Live setting that could not be applied (the old value kept)
    file_note: str = ""  # a file opened while live: what the session kept (see the handler)

    @property
    def timecode(self) -> str:
        """The label of the frame last shown ("" before one); made when asked, not on
        every tick."""
        if self.timecode_frame is None or self.timecode_rate is None:
            return ""
        return str(Timecode(self.timecode_frame, self.timecode_rate))

    @property
    def rate(self) -> str:
        return "" if self.timecode_rate is None else self.timecode_rate.spelling


def frame_seconds(scene: bpy.types.Scene) -> float:
    """Seconds one frame lasts at the scene's rate (the delays' unit)."""
    return scene.render.fps_base / scene.render.fps


class LiveSession:
    """One live session (see the module docstring). Units: seconds, metres.

    ``rig_name`` and ``profile`` bind performer ``performer`` (default 0) to the first
    character; :meth:`bind` adds more (one armature per performer, from one stream).
    ``lock_to_studio``: lock the ticks to the studio frame clock when the stream carries
    timecode (False: always free, on this machine's timer and capture-clock mapping).
    ``catch_up_frames``: the most frames a locked tick solves (not shown) for the frames
    no tick ran in (:class:`..live.frame_lock.FrameLock`'s ``max_catch_up``);
    ``history_s``: seconds of frames the receiver keeps (they must cover a catch-up). A
    render node, whose renders take many frames, asks for more of both.
    """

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
        target: DriveTarget | str = DriveTarget.AUTO,
        delays: LiveDelays | None = None,
        lens: LensCalibration | None = None,
        drive_camera: bool = True,
        camera_name: str | None = None,
        performer: int = 0,
        lock_to_studio: bool = True,
        catch_up_frames: int = MAX_CATCH_UP,
        history_s: float = DEFAULT_HORIZON_S,
    ) -> None:
        self.characters: list[LiveCharacter] = [LiveCharacter(rig_name, performer, profile, tables)]
        self.method = RetargetMethod(method)
        self.target = DriveTarget(target)
        self.delays = delays or LiveDelays()
        self.drive_camera = drive_camera
        self.lock_to_studio = lock_to_studio
        self.camera = LiveStudioCamera(lens or LensCalibration(), camera_name)
        self.receiver = LiveReceiver(
            port, address=address, multicast_group=multicast_group, horizon_s=history_s
        )
        self.bridge_status: BridgeStatusListener | None = None
        self.calibration: CalibrationWizard | None = None
        self.calibration_performer = performer
        self.last_calibration_message = ""
        self.recording: LiveRecording | None = None  # the last one started (its times kept)
        self.recording_bakes: list[BakeResult] = []  # one per character, of the last bake
        self.status = LiveStatus()
        self.frame_lock = FrameLock(max_catch_up=catch_up_frames)
        # Called with (frame count, performer id, CharacterPose, late) for every locked
        # frame shown (late: the newest frame stood in for a body frame that never came):
        # for logging what a render node showed (``lucy live --pose-log``).
        self.on_pose = None
        # Seconds each stage of the last applied tick took (align, solve,
        # channels_and_write, camera): for the benchmark and for "where does time go".
        self.stage_s: dict[str, float] = {}
        # The control channel (:mod:`.live_control`): a ControlPublisher (the operator
        # publishes this session's state) or a ControlListener (a render node applies the
        # operator's before each frame); closed by :meth:`stop`. ``control_log``: what a
        # node applied, one line each, with the revision.
        self.control: ControlPublisher | ControlListener | None = None
        self.control_log: list[str] = []
        self._grid_estimate = GridEstimate()
        self._next_link_check_ns = 0
        # The truth told on air (:mod:`..live.on_air`): the last verdict, when a pose was
        # last applied (local monotonic ns), capture -> shown of every show (bounded).
        self.on_air = on_air.OnAir(on_air.STOPPED)
        self.shown_latency = on_air.ShownLatency()
        self.last_applied_ns: int | None = None
        self.last_shown_frame: int | None = None  # locked: the studio frame last applied
        self._tick_now_ns = 0
        # Called as follow(session, scene) first thing every tick: a session made from the
        # Live settings re-reads them (:func:`.live_settings.follow_settings`), so an edit
        # reaches it within one tick. None (``lucy live``, render nodes): the session keeps
        # what it was made with.
        self.follow = None
        self.lens_settings_key: tuple | None = None  # what the follow last built the lens of

    # -- characters --------------------------------------------------------------------
    @property
    def primary(self) -> LiveCharacter:
        """The first bound character (what the calibration, tables and recording bake of a
        one-performer studio work on)."""
        return self.characters[0]

    @property
    def rig_name(self) -> str:
        return self.primary.rig_name

    @property
    def profile(self) -> PerformerProfile | None:
        return self.primary.profile

    @profile.setter
    def profile(self, profile: PerformerProfile | None) -> None:
        self.primary.profile = profile
        self.primary.forget_scene()

    def bind(
        self,
        rig_name: str,
        performer: int,
        profile: PerformerProfile | None = None,
        target: DriveTarget | str | None = None,
    ) -> LiveCharacter:
        """Drive the armature ``rig_name`` with performer ``performer``'s frames (replacing
        that performer's or that rig's binding). ``profile`` None: the one the bridge
        announces for that performer (a virtual one), else calibrate. ``target`` None:
        the session's."""
        self.characters = [
            c for c in self.characters if c.performer != performer and c.rig_name != rig_name
        ]
        character = LiveCharacter(rig_name, performer, profile, target=target)
        self.characters.append(character)
        self.characters.sort(key=lambda c: c.performer)
        return character

    def character_for(self, performer: int) -> LiveCharacter | None:
        return next((c for c in self.characters if c.performer == performer), None)

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> LiveSession:
        """Bind the frame port (``LiveReceiverError`` if it cannot) and, to learn the
        bridge's devices, cast, frame clock and virtual performers' profiles, the status
        port next to it."""
        self.receiver.start()
        self.status.state = "waiting"
        self.status.message = f"listening on {self.receiver.port}"
        try:
            # Status only from the host the frames come from: a forged one must not set
            # the cast, the frame clock or a performer's profile.
            receiver = self.receiver
            self.bridge_status = BridgeStatusListener(
                receiver.port + 1, receiver.address, source=lambda: receiver.sender
            ).start()
        except OSError as error:  # frames still work; only the bridge's status is missed
            self.bridge_status = None
            self.status.message += f" (no bridge status: {error})"
        return self

    def stop(self) -> None:
        """Close the sockets, join the threads, close any recording (idempotent)."""
        self.receiver.stop()
        if self.control is not None:
            self.control.close()
        if self.bridge_status is not None:
            self.bridge_status.stop()
            self.bridge_status = None
        self.status.state = "stopped"
        self.on_air = on_air.OnAir(on_air.STOPPED)

    def note_file_opened(self, path: str) -> None:
        """Say, in :attr:`LiveStatus.file_note`, that ``path`` ("": a new file) was opened
        while this session ran and what the session kept."""
        name = path.replace("\\", "/").rsplit("/", 1)[-1] or "a new file"
        where = f"{self.receiver.address}:{self.receiver.port}"
        follows = "; its delays and lens apply now" if self.follow is not None else ""
        self.status.file_note = (
            f"{name} opened while live: the session goes on, listening on {where}{follows}"
        )

    def forget_scene(self) -> None:
        """After undo or a file load: read the rigs afresh on the next tick (by name;
        Python references to the old file's data are dead)."""
        for character in self.characters:
            character.forget_scene()

    @property
    def lens(self) -> LensCalibration:
        """The studio camera's lens calibration (a new one applies from the next tick)."""
        return self.camera.lens

    @lens.setter
    def lens(self, lens: LensCalibration) -> None:
        self.camera.lens = lens

    # -- the studio clock --------------------------------------------------------------
    def frame_grid(self) -> FrameGrid | None:
        """The studio frame clock the ticks lock to: the one the bridge announces, else
        as estimated from the frames' timecodes (:class:`..live.frame_lock.GridEstimate`),
        else None (the stream has no timecode: free)."""
        if self.bridge_status is not None:
            grid = self.bridge_status.frame_grid()
            if grid is not None:
                return grid
        newest = self.receiver.newest()
        if newest is None:
            return self._grid_estimate.grid
        return self._grid_estimate.observe(newest.studio_time_ns, newest.timecode)

    def frame_seconds(self, scene: bpy.types.Scene) -> float:
        """Seconds a delay's frame lasts: the studio's frame when locked, else the scene's."""
        grid = self.frame_grid() if self.lock_to_studio else None
        return grid.frame_ns / 1e9 if grid is not None else frame_seconds(scene)

    def frame_lock_stats(self) -> FrameLockStats:
        return self.frame_lock.stats()

    def seconds_to_next_tick(self, scene: bpy.types.Scene) -> float:
        """What the timer waits before the next tick: to the next studio frame's target
        moment when locked, else one frame at the scene's rate."""
        grid = self.frame_grid() if self.lock_to_studio else None
        if grid is None:
            return frame_seconds(scene)
        return self.frame_lock.seconds_to_next(grid, time.time_ns())

    # -- what the panel and the summary say (:mod:`..live.on_air`) -------------------
    def capture_to_shown(self, now_ns: int | None = None) -> tuple[float | None, float | None, int]:
        """(median ms, p95 ms, shows) of capture -> shown over the last second: the moment
        each pose was written minus its frame's capture (free) or studio (locked) time."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        return self.shown_latency.last_second(now)

    def on_air_line(self, now_ns: int | None = None) -> str:
        """The one on-air line: live, holding the last pose since T, no signal, waiting,
        error or stopped (the last tick's verdict, its times counted to ``now_ns``; locked,
        holding and no signal name the timecode last shown)."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        state = self.status.state
        shown, rate = self.last_shown_frame, self.status.timecode_rate
        if state in (on_air.HOLDING, on_air.NO_SIGNAL) and shown is not None and rate:
            return f"{self.on_air.line(now)}; last shown {Timecode(shown, rate)}"
        if state in (on_air.LIVE, on_air.HOLDING, on_air.NO_SIGNAL, on_air.ERROR):
            return self.on_air.line(now)
        message = self.status.message
        return f"{state}: {message}" if message else state

    def device_lines(self, now_ns: int | None = None) -> list[on_air.DeviceLine]:
        """Every device's health (:func:`..live.on_air.device_lines`): the first
        character's body points, camera and strain, every further character's body
        points (labelled by its rig), and the bridge's own status of each device."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        performer = self.primary.performer
        stats = self.receiver.stats(now, performer=performer)
        others = tuple(
            (
                f"{c.rig_name} (performer {c.performer})",
                self.receiver.stats(now, performer=c.performer).point_status,
            )
            for c in self.characters[1:]
        )
        latest = self.bridge_status.latest() if self.bridge_status is not None else None
        table, age = (None, None) if latest is None else (latest[0], time.monotonic() - latest[1])
        return on_air.device_lines(
            stats.point_status,
            stats.strain_status,
            stats.camera_status,
            self.receiver.newest_of(performer),
            table,
            age,
            others,
        )

    def truth_summary(self, now_ns: int | None = None) -> dict:
        """The on-air state, devices and capture -> shown as plain data (``lucy live
        --summary``; :func:`..live.on_air.summary`)."""
        now = time.monotonic_ns() if now_ns is None else now_ns
        result = on_air.summary(self.on_air, self.device_lines(now), self.shown_latency, now)
        result["on_air"] = self.status.state
        result["on_air_line"] = self.on_air_line(now)
        return result

    # -- recording (:mod:`.live_recording`) --------------------------------------------
    def start_recording(self, path) -> None:
        """Record every received frame to the take ``path`` (crash-safe, on the receiver's
        thread), with a header that lets ``lucy bake`` reproduce this session: the
        performer profile (when known) and the lens calibration.

        The take starts like a take: at the first tick whose body frame lies inside the
        recording, the solver's filters and planted feet start afresh, and from then on
        the capture time of every pose shown is noted (:attr:`recorded_times_s`), so that
        :meth:`stop_recording_and_bake` keys the very poses that were shown live."""
        frame_s = self.frame_seconds(bpy.context.scene)
        self.recording = start_recording(
            self.receiver, path, self.profile, self.lens, self.delays, frame_s, self.cast()
        )

    def cast(self) -> list[dict]:
        """The bound performers as a take header's cast: id, name (the bridge's, when it
        announces one), devices, profile (the one driving the character)."""
        announced = self.bridge_status.cast() if self.bridge_status is not None else {}
        cast = []
        for character in self.characters:
            entry = announced.get(character.performer) or {}
            profile = character.profile
            cast.append(
                {
                    "id": character.performer,
                    "name": entry.get("name") or f"performer {character.performer}",
                    "devices": list(entry.get("devices") or []),
                    "profile": profile.to_dict() if profile is not None else None,
                }
            )
        return cast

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
        """Stop recording and bake the take onto each character's rig (its performer, its
        profile and tables; this session's method, target and delays), keyed at the
        capture times solved live. Returns the first character's result; all are in
        :attr:`recording_bakes`."""
        grid = self.frame_grid() if self.lock_to_studio else None
        options = BakeOptions(
            method=self.method,
            target=self.target,
            tables=self.tables,
            profile=self.profile,
            delays=self.delays,
            # Locked, the delays were frames of the studio's rate: the bake keys at it.
            fps=float(grid.rate.fps) if grid is not None else None,
            delay_frame_s=self.frame_seconds(scene),
        )
        callbacks = {k: v for k, v in (("progress", progress), ("report", report)) if v}
        rigs = [
            (
                c.rig_name,
                replace(
                    options,
                    performer=c.performer,
                    profile=c.profile,
                    tables=c.tables,
                    target=c.target or self.target,
                ),
            )
            for c in self.characters
        ]
        self.recording_bakes = bake_recording(
            self.receiver, self.recording, rigs, scene, **callbacks
        )
        return self.recording_bakes[0]

    # -- calibration (:mod:`.live_calibration`) ----------------------------------------
    def start_calibration(
        self,
        height_guess_m: float = 1.70,
        countdown_s: float = 3.0,
        hold_s: float = 1.0,
        performer: int | None = None,
    ) -> CalibrationWizard:
        """Begin the guided calibration of ``performer`` (default: the first bound): the
        steps of :data:`..core.calibration.STEPS`, each captured automatically when the
        performer holds still for ``hold_s`` seconds; when the last is captured the new
        profile drives that performer's character at once."""
        performer = self.primary.performer if performer is None else performer
        if self.character_for(performer) is None:
            raise ValueError(f"performer {performer} drives no rig here: bind it first")
        self.calibration = CalibrationWizard.begin(height_guess_m, countdown_s, hold_s)
        self.calibration_performer = performer
        return self.calibration

    def redo_calibration_step(self, name: str | None = None) -> None:
        """Perform ``name`` (default: the last captured step) again, and those after it."""
        if self.calibration is None:
            raise ValueError("no calibration under way: start one first")
        self.calibration.redo(name)

    def cancel_calibration(self) -> None:
        self.calibration = None

    def _calibrate(self, scene: bpy.types.Scene) -> None:
        """Feed the calibration its performer's new body frames; on its last step,
        the new profile drives that performer's character (the first character's is kept
        in the .blend too) and the wizard closes."""
        wizard = self.calibration
        performer = self.calibration_performer
        profile = wizard.feed_new_frames(self.receiver, performer)
        if profile is None:
            return
        character = self.character_for(performer)
        if character is not None:
            character.profile = profile
            character.forget_scene()  # the solver is rebuilt on the new profile
        if character is self.primary:
            scene.lucy.live.profile_json = json.dumps(profile.to_dict(), sort_keys=True)
        self.calibration = None
        self.last_calibration_message = wizard.message

    # -- tables ------------------------------------------------------------------------
    @property
    def _solver(self) -> Solver | None:
        return self.primary.solver

    @property
    def tables(self) -> CorrespondenceTables | None:
        return self.primary.tables

    @tables.setter
    def tables(self, tables: CorrespondenceTables) -> None:
        """Edited tables apply from the next tick on."""
        self.primary.tables = tables

    def current_samples(self, scene: bpy.types.Scene | None = None):
        """The first character's sensor samples (N = 1) shown now (now minus the body
        delay), or None before the first frame: what a captured table row takes."""
        scene = scene or bpy.context.scene
        performer = self.primary.performer
        grid = self.frame_grid() if self.lock_to_studio else None
        if grid is not None:
            frame = grid.frame_at(time.time_ns())
            body = grid.instant_ns(frame, self.delays.body_frames)
            sample = self.receiver.sample_at_studio(body, performer)
        else:
            body_s, _camera_s, _lens_s = self.delays.behind_now_s(frame_seconds(scene))
            receiver = self.receiver
            sample = receiver.sample_at(receiver.capture_time_for(body_s), performer)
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
    def _profile_from_bridge(self, performer: int) -> PerformerProfile | None:
        """The profile the bridge announces for ``performer`` (a virtual performer), if any."""
        if self.bridge_status is None:
            return None
        entry = self.bridge_status.cast().get(performer)
        if entry and entry.get("profile"):
            return PerformerProfile.from_dict(entry["profile"])
        return None

    def tick(
        self,
        scene: bpy.types.Scene | None = None,
        now_ns: int | None = None,
        studio_now_ns: int | None = None,
    ) -> bool:
        """Apply the frame of this moment to the rigs and the camera. Returns whether a
        pose was applied. Never raises (errors go to :attr:`status`).

        Locked (the stream carries timecode): the moment is the studio frame containing
        ``studio_now_ns`` (default: this machine's realtime clock, ns since the Unix
        epoch). Free: ``now_ns`` (default: ``time.monotonic_ns()``) minus the delays."""
        self.status.ticks += 1
        try:
            if self.follow is not None:
                self.follow(self, scene or bpy.context.scene)
            if self.control is not None:
                live_control.apply_control(self)  # a node: the operator's state first
            applied = self._tick(scene or bpy.context.scene, now_ns, studio_now_ns)
            if self.control is not None:
                live_control.publish_control(self)  # the operator: what this tick holds
            return applied
        except Exception as error:  # the tick must never take Blender's timer down
            self.status.state = "error"
            self.status.last_error = f"{type(error).__name__}: {error}"
            self.status.message = self.status.last_error
            self.on_air = on_air.OnAir.error(self.status.message)
            return False

    def _ready_characters(self, scene: bpy.types.Scene) -> list | None:
        """Stage one of a tick: each character's armature (by name), the calibration fed,
        a profile, the rig prepared and the tables in sync: ``[(character, armature)]``,
        or None (and the status says why) when the session cannot drive yet."""
        if self.calibration is not None:
            self._calibrate(scene)
        ready = []
        for character in self.characters:
            arm_obj = character.armature()
            if arm_obj is None:
                self.status.state = "error"
                self.status.message = f"no armature named {character.rig_name!r} in this file"
                self.on_air = on_air.OnAir.error(self.status.message)
                return None
            if character.profile is None:
                character.profile = self._profile_from_bridge(character.performer)
                if character.profile is None:
                    self.status.state = "waiting"
                    self.status.message = (
                        f"no profile for performer {character.performer}: calibrate, load "
                        "one, or stream a virtual performer"
                    )
                    return None
                note_profile(self.receiver, self.recording, character.performer, character.profile)
            character.ready(arm_obj, self.method, self.target)
            ready.append((character, arm_obj))
        return ready

    def recheck_link_next_tick(self) -> None:
        """Look at the link (clock offset, unknown and unbound performers) on the next
        tick rather than up to half a second later, as after a stream has ended."""
        self._next_link_check_ns = 0

    def _check_link(self, now_ns: int) -> None:
        """Twice a second: the receiver's clock against the bridge's, and performer ids
        nobody should apply (unknown to the cast) or nobody does (bound to no rig)."""
        if now_ns < self._next_link_check_ns:
            return
        self._next_link_check_ns = now_ns + LINK_CHECK_NS
        status = self.status
        offset = self.receiver.stats(now_ns).studio_clock_offset_ms
        status.clock_offset_ms = offset
        status.clock_warning = ""
        if offset is not None and abs(offset) > CLOCK_SKEW_WARN_MS:
            status.clock_warning = (
                f"this machine's clock is {offset / 1000:+.1f} s from the bridge's studio "
                "clock: poses, camera and timecode are misaligned; keep both on PTP or NTP"
            )
        seen = self.receiver.performers()
        cast = self.bridge_status.cast() if self.bridge_status is not None else {}
        known = set(cast) or {c.performer for c in self.characters}
        status.unknown_performers = {p: n for p, n in seen.items() if p not in known}
        bound = {c.performer for c in self.characters}
        status.unbound_performers = tuple(sorted(p for p in known if p not in bound))

    def _tick(self, scene: bpy.types.Scene, now_ns: int | None, studio_now_ns: int | None) -> bool:
        ready = self._ready_characters(scene)
        if ready is None:
            return False
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        self._tick_now_ns = now_ns
        self._check_link(now_ns)
        grid = self.frame_grid() if self.lock_to_studio else None
        self.status.locked = grid is not None
        if grid is None:
            return self._tick_free(scene, ready, now_ns)
        studio_now_ns = time.time_ns() if studio_now_ns is None else studio_now_ns
        return self._tick_locked(scene, ready, grid, studio_now_ns)

    def _tick_free(self, scene: bpy.types.Scene, ready: list, now_ns: int) -> bool:
        """Free: this machine's timer, "now minus delay" mapped to the capture clock."""
        frame_s = frame_seconds(scene)
        receiver = self.receiver
        body_s, camera_s, lens_s = self.delays.behind_now_s(frame_s)
        body_time = receiver.capture_time_for(body_s, now_ns)

        def sample_of(character: LiveCharacter):
            return receiver.sample_at(body_time, character.performer)

        def cameras():
            performer = self.primary.performer
            pose = receiver.camera_at(receiver.capture_time_for(camera_s, now_ns), performer)
            if pose is not None and lens_s != camera_s:
                lens_time = receiver.capture_time_for(lens_s, now_ns)
                return pose, receiver.camera_at(lens_time, performer) or pose
            return pose, pose

        return self._show(scene, ready, sample_of, cameras, receiver.capture_time_for(0.0, now_ns))

    def _tick_locked(
        self, scene: bpy.types.Scene, ready: list, grid: FrameGrid, studio_now_ns: int
    ) -> bool:
        """Locked: this tick belongs to the studio frame N containing ``studio_now_ns``;
        the body is taken at the start of N minus the body delay, the camera and the lens
        at theirs, all on the studio time line (the same instants on every machine)."""
        receiver = self.receiver
        delays = self.delays
        status = self.status
        frame = grid.frame_at(studio_now_ns)
        body_ns = grid.instant_ns(frame, delays.body_frames)
        span = receiver.studio_span(self.primary.performer)
        if span is None or body_ns < span[0]:
            status.state = "waiting"
            status.message = "no frames for this timecode yet"
            return False
        plan = self.frame_lock.plan(grid, studio_now_ns)
        status.timecode_frame, status.timecode_rate = plan.frame, grid.rate
        if plan.repeat:
            return False
        if plan.restart:
            for character, _arm in ready:
                character.reset()
            # The filters' history starts where the stream does, not where this machine
            # happened to lock: another machine that locked a tick earlier or later then
            # holds the same history (within MAX_REPLAY frames of the stream's start).
            first = grid.frame_at(span[0]) - 1
            while grid.instant_ns(first, delays.body_frames) < span[0]:
                first += 1
            plan = replace(plan, missed=tuple(range(max(first, frame - MAX_REPLAY), frame)))
        verdict = self._judge(usable_points=POINT_COUNT)  # the age alone: no sample yet
        if not verdict.show:  # the stream has stopped: nothing new to show
            self._hold(verdict)
            self.frame_lock.hold(late=False)
            return False
        if body_ns > span[1]:  # the body frame for this timecode has not arrived yet
            status.late += 1
            if self.frame_lock.held_in_a_row < MAX_CATCH_UP:
                # Hold the pose shown; the next tick solves this frame with its own data,
                # so every machine still shows the same pose for the same timecode.
                self.frame_lock.hold()
                status.message = "late: the body frame for this timecode has not arrived"
                return False
            # Late for longer (a clock ahead of the bridge's, a delay shorter than the
            # network's): show the newest frame rather than freeze.
            late = True
        else:
            late = False
            self.frame_lock.shown_on_time()
        if plan.missed:
            self._catch_up(ready, grid, plan)

        def sample_of(character: LiveCharacter):
            return receiver.sample_at_studio(body_ns, character.performer)

        def cameras():
            performer = self.primary.performer
            pose = receiver.camera_at_studio(
                grid.instant_ns(plan.frame, delays.camera_frames), performer
            )
            if pose is not None and delays.lens_frames != delays.camera_frames:
                lens_ns = grid.instant_ns(plan.frame, delays.lens_frames)
                return pose, receiver.camera_at_studio(lens_ns, performer) or pose
            return pose, pose

        return self._show(
            scene, ready, sample_of, cameras, studio_now_ns, frame=plan.frame, late=late
        )

    def _catch_up(self, ready: list, grid: FrameGrid, plan: TickPlan) -> None:
        """Solve the frames the clock moved past without a tick (not shown), so that the
        solver's filters see every studio frame, as on a machine that missed none."""
        recording = self.recording if self.receiver.recording else None
        for missed in plan.missed:
            body_ns = grid.instant_ns(missed, self.delays.body_frames)
            for character, _arm in ready:
                sample = self.receiver.sample_at_studio(body_ns, character.performer)
                if sample is None:
                    continue
                if (
                    character is self.primary
                    and recording is not None
                    and recording.note_shown(sample.capture_time_ns, shown=False)
                ):
                    character.reset()  # the take's first pose: it starts like a take
                character.solve(sample)

    def _judge(self, usable_points: int) -> on_air.OnAir:
        """The on-air verdict at this tick (:func:`..live.on_air.judge`)."""
        now = self._tick_now_ns
        age_s = self.receiver.seconds_since_newest(now)
        return on_air.judge(
            None if age_s is None else now - round(age_s * 1e9),
            self.last_applied_ns,
            usable_points,
            now,
            self.receiver.stale_after_s,
            self.receiver.lost_after_s,
        )

    def _hold(self, verdict: on_air.OnAir) -> None:
        """Show nothing new: the pose on screen stays; the status says why."""
        self.on_air = verdict
        self.status.state = verdict.state
        self.status.message = verdict.line(self._tick_now_ns)

    def _show(
        self,
        scene,
        ready: list,
        sample_of,
        cameras,
        clock_now_ns: int,
        frame: int | None = None,
        late: bool = False,
    ) -> bool:
        """Solve and write each character's sample (``sample_of(character)``), then the
        camera (``cameras()`` -> pose, lens); count and time it. Nothing is solved or
        applied when the on-air verdict says hold (the stream stopped, or the first
        character's frame has no usable body point); a character whose own frame has
        none keeps its pose. ``clock_now_ns``: this tick's start on the frames' clock
        (studio time locked, capture clock free), for capture -> shown."""
        clock = time.perf_counter
        started = clock()
        samples = [sample_of(character) for character, _arm in ready]
        if samples[0] is None:
            self.status.state = "waiting"
            self.status.message = "no frames yet"
            self.on_air = on_air.OnAir(on_air.WAITING, reason="no frames yet")
            return False
        verdict = self._judge(int(np.count_nonzero(samples[0].valid)))
        if not verdict.show:
            self._hold(verdict)
            return False
        samples = [s if s is not None and s.valid.any() else None for s in samples]
        aligned = clock()
        poses = []
        recording = self.recording
        for (character, _arm), sample in zip(ready, samples, strict=True):
            if sample is None:
                poses.append(None)
                continue
            if (
                character is self.primary
                and self.receiver.recording
                and recording is not None
                and recording.note_shown(sample.capture_time_ns)
            ):
                character.reset()  # the take's first pose: it starts like a take
            poses.append(character.solve(sample))
        solved = clock()
        for (character, arm_obj), pose in zip(ready, poses, strict=True):
            if pose is not None:
                character.write_pose(arm_obj, pose)
                if self.on_pose is not None and frame is not None:
                    self.on_pose(frame, character.performer, pose, late)
        written = clock()
        if self.drive_camera:
            pose, lens = cameras()
            self.camera.drive(scene, pose, lens)
        self.stage_s = {
            "align": aligned - started,
            "solve": solved - aligned,
            "channels_and_write": written - solved,
            "camera": clock() - written,
        }
        self.receiver.note_applied()
        elapsed_ns = round((clock() - started) * 1e9)
        shown_time = samples[0].studio_time_ns if frame is not None else samples[0].capture_time_ns
        if shown_time is not None:
            self.shown_latency.add(
                self._tick_now_ns + elapsed_ns, clock_now_ns + elapsed_ns - shown_time
            )
        self.last_applied_ns = self._tick_now_ns
        if frame is not None:
            self.last_shown_frame = frame
        self.on_air = verdict
        self.status.applied += 1
        self.status.state = "live"
        self.status.message = ""
        return True

    def write_pose(self, arm_obj: bpy.types.Object, pose: CharacterPose) -> None:
        """One solved frame into the first character's rig, converted with the plan the
        bake converts with (:mod:`..core.rig_channels`)."""
        self.primary.write_pose(arm_obj, pose)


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
    """The ``bpy.app.timers`` function: one tick per studio frame (locked) or at the
    scene's frame rate (free), and the Lucy panels redrawn a few times a second. A plain
    function: tests call it directly."""
    session = active_session()
    if session is None:
        return None
    scene = bpy.context.scene
    session.tick(scene)
    now = time.monotonic()
    if now - _last_redraw[0] >= _REDRAW_EVERY_S:
        _last_redraw[0] = now
        _redraw_sidebars()
    return session.seconds_to_next_tick(scene)


def _redraw_sidebars() -> None:
    window_manager = bpy.context.window_manager
    for window in window_manager.windows if window_manager else ():
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                for region in area.regions:
                    if region.type == "UI":
                        region.tag_redraw()


@persistent
def after_load_or_undo(*args) -> None:
    """Persistent ``load_post``/``undo_post``/``redo_post`` handler: the running session
    (which survives a file load) reads the rig afresh by name.

    A file opened while live (``load_post`` passes the path, a ``str``; undo passes the
    scene) does not stop the session: on air, opening a file must not cut the picture,
    and the studio's bridge keeps sending where the session listens. The session keeps
    its address and port (a socket is not moved under a running show); the panel shows
    that port, says when the opened file names another (it applies at the next Start)
    and notes the file (:attr:`LiveStatus.file_note`)."""
    session = active_session()
    if session is None:
        return
    session.forget_scene()
    if args and isinstance(args[0], str):
        session.note_file_opened(args[0])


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
