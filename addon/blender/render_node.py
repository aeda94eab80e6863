"""A render node: a headless Blender that puts the program picture out, frame by frame of
the studio clock, and never holds the stream up.

The node runs its own :class:`.live_session.LiveSession` locked to the studio's frame
clock (the same solve, on the same frames, as the operator's session and every other
node), and after each studio frame it shows, renders it through the studio camera
(:class:`.program_render.ProgramRenderer`) and hands the picture to its outputs: frames
named by timecode, the program video, NDI. The receiver's thread keeps the stream whatever
a render costs; when a render takes longer than a frame, the next frame the node renders
is the newest one due (the frames in between are solved, so the filters see every frame,
but not rendered), and it counts them as skipped. Every frame due is either rendered or
skipped: ``due == rendered + skipped``.

What the node counts and times (seconds, then medians and p95 in milliseconds in the
summary): the solve (align and solve), the pose write (channels, write, camera), the
depsgraph, the render and the output; and capture-to-output latency: the moment the
outputs had the frame, on the studio clock (this machine's clock corrected by the
receiver's estimate of its offset from the bridge's), minus the studio instant the frame's
body was captured at (the start of its timecode frame minus the body delay).

An output that fails (a full disk, an unwritable folder) stops, says so once, and the
node goes on with the others; the render loop never raises for an output.

Objects are held by name; ``bpy`` is touched on the main thread only.
"""

from __future__ import annotations

import contextlib
import json
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, Protocol

import numpy as np

from ...common.timecode import FrameGrid, Rate, Timecode
from ..program.node_status import NODE_STATUS_FORMAT, NODE_STATUS_VERSION
from .live_session import LiveSession

STATUS_EVERY_NS: Final = 500_000_000  # the status datagram, twice a second
LATE_RETRY_S: Final = 0.002  # a frame whose body has not arrived: look again this soon
STAGES: Final = ("solve", "pose_write", "depsgraph", "render", "output")


class StopOnSignal:
    """While entered, SIGINT and SIGTERM ask a headless loop to stop (``bool(stop)`` is
    True) instead of killing the process, so it finishes its outputs and writes its
    summary: what Ctrl-C, or a studio's process supervisor, means for a render node or a
    headless live session. The handlers before are restored on exit. Outside the main
    thread (where Python cannot set handlers) it does nothing."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict = {}

    def __bool__(self) -> bool:
        return self.requested

    def _handle(self, signum, _frame) -> None:
        self.requested = True

    def __enter__(self) -> StopOnSignal:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *_exc) -> None:
        import signal

        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


class Renderer(Protocol):
    """What the node renders with (:class:`.program_render.ProgramRenderer`)."""

    def render(self) -> dict[str, float]: ...

    def write(self, path: Path) -> float: ...

    def pixels(self) -> np.ndarray: ...


class ProgramOutput(Protocol):
    """One output of the program picture. ``put`` is given the renderer holding the
    frame just rendered, its frame count and its rate; ``held``: a studio frame not
    rendered (skipped, or not due), for which the picture before it stands; ``close``
    finishes the output (the video is encoded there). Any may raise: the node stops that
    output."""

    name: str

    def put(self, renderer: Renderer, frame: int, rate: Rate) -> None: ...

    def held(self, frame: int, rate: Rate) -> None: ...

    def close(self) -> None: ...


def frame_file_name(frame: int, rate: Rate, suffix: str = ".png") -> str:
    """A frame's file name from its timecode: ``10-00-00-00.png`` (``10-00-00_00.png`` at
    a drop-frame rate), safe on every file system and sorted in time order within a day."""
    label = str(Timecode(frame, rate))
    return label.replace(":", "-").replace(";", "_") + suffix


@dataclass
class FrameFiles:
    """Each rendered frame as a file named by timecode in ``folder`` (written under a
    temporary name, then renamed). ``shown`` lists, per studio frame in order from the
    first rendered, the file that stands for it (a frame not rendered: the one before
    it), for the program video."""

    folder: Path
    suffix: str = ".png"
    name: str = "frames"
    shown: list[Path] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def put(self, renderer: Renderer, frame: int, rate: Rate) -> None:
        path = self.folder / frame_file_name(frame, rate, self.suffix)
        renderer.write(path)
        self.shown.append(path)

    def held(self, frame: int, rate: Rate) -> None:
        if self.shown:  # before the first frame there is nothing to hold
            self.shown.append(self.shown[-1])

    def close(self) -> None:
        pass


@dataclass
class Stage:
    """The seconds one stage took, per rendered frame."""

    seconds: list[float] = field(default_factory=list)

    def add(self, value: float) -> None:
        self.seconds.append(value)

    def summary_ms(self) -> dict:
        return _quantiles_ms(self.seconds)


def _quantiles_ms(seconds: list[float]) -> dict:
    if not seconds:
        return {"median": None, "p95": None, "max": None}
    values = np.asarray(seconds) * 1000.0
    return {
        "median": round(float(np.median(values)), 3),
        "p95": round(float(np.quantile(values, 0.95)), 3),
        "max": round(float(values.max()), 3),
    }


class RenderNode:
    """The node's loop around a locked :class:`LiveSession` (see the module docstring).

    The control channel is the session's (``session.control``, applied in its tick).
    ``status_to``: (host, port) the status
    datagram goes to, or None; ``name``: how the node calls itself there. ``every``: the
    frames due are those whose frame count is a multiple of it (1: every studio frame; 2:
    every second, the same ones on every node, so a preview node at half rate still
    renders timecodes the program node renders too). The session still solves every
    frame, and the outputs hold the picture through the frames not due (a video stays at
    the studio rate)."""

    def __init__(
        self,
        session: LiveSession,
        renderer: Renderer,
        outputs: list[ProgramOutput],
        *,
        name: str = "render-node",
        status_to: tuple[str, int] | None = None,
        report: Callable[[str], None] = print,
        every: int = 1,
    ) -> None:
        if every < 1:
            raise ValueError(f"every {every}: expected 1 or more (frames)")
        self.every = every
        self.session = session
        self.renderer = renderer
        self.outputs = list(outputs)
        self.name = name
        self.report = report
        self.stages = {stage: Stage() for stage in STAGES}
        self.latency_s: list[float] = []
        self.rendered = 0
        self.skipped = 0
        self.first_frame: int | None = None
        self.last_frame: int | None = None  # the last studio frame accounted for
        self.last_rendered: int | None = None
        self.rate: Rate | None = None
        self.failed_outputs: dict[str, str] = {}
        self._status_to = status_to
        self._status_socket = None
        self._next_status_ns = 0
        if status_to is not None:
            self._status_socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._status_socket.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)

    # -- one step ----------------------------------------------------------------------
    @property
    def due(self) -> int:
        return self.rendered + self.skipped

    def step(self, scene, studio_now_ns: int | None = None) -> bool:
        """One tick of the session and, when it showed a new studio frame, its render and
        outputs. Returns whether a frame was rendered. Tests call it with a studio time."""
        session = self.session
        started = time.perf_counter()
        shown = session.tick(scene, studio_now_ns=studio_now_ns)
        tick_s = time.perf_counter() - started
        frame = session.status.timecode_frame
        if not shown or frame is None or not session.status.locked:
            self._maybe_send_status()
            return False
        grid = session.frame_grid()
        if frame % self.every:  # shown (solved) but not due: the picture is held
            self._count_skipped_up_to(frame, grid.rate)
            self._pass(frame, grid.rate, due=False)
            if self.last_frame is not None:
                self.last_frame = frame
            self._maybe_send_status()
            return False
        self._count_skipped_up_to(frame, grid.rate)
        self._render(scene, frame, grid, tick_s)
        self._maybe_send_status()
        return True

    def _count_skipped_up_to(self, frame: int, rate: Rate) -> None:
        """Frames due since the last one rendered and not rendered: skipped."""
        if self.rate is not None and rate != self.rate:
            self.last_frame = None  # the studio changed its rate: count afresh from here
        self.rate = rate
        if self.last_frame is not None and frame > self.last_frame + 1:
            for missed in range(self.last_frame + 1, frame):
                self._pass(missed, rate, due=missed % self.every == 0)
        if self.first_frame is None and frame % self.every == 0:
            self.first_frame = frame

    def _pass(self, frame: int, rate: Rate, due: bool) -> None:
        """A studio frame not rendered: skipped when it was due; the outputs hold."""
        self.skipped += due
        for output in self._live_outputs():
            try:
                output.held(frame, rate)
            except Exception as error:
                self._fail(output, error)

    def _render(self, scene, frame: int, grid: FrameGrid, tick_s: float) -> None:
        stage_s = self.session.stage_s
        pose_write_s = stage_s.get("channels_and_write", 0.0) + stage_s.get("camera", 0.0)
        # The solve: the whole tick but the write, so the frames solved and not rendered
        # (the catch-up after a slow render) are in it.
        self.stages["solve"].add(max(0.0, tick_s - pose_write_s))
        self.stages["pose_write"].add(pose_write_s)
        costs = self.renderer.render()
        self.stages["depsgraph"].add(costs.get("depsgraph", 0.0))
        self.stages["render"].add(costs.get("render", 0.0))
        started = time.perf_counter()
        for output in self._live_outputs():
            try:
                output.put(self.renderer, frame, grid.rate)
            except Exception as error:
                self._fail(output, error)
        self.stages["output"].add(time.perf_counter() - started)
        self.rendered += 1
        self.last_frame = self.last_rendered = frame
        body_ns = grid.instant_ns(frame, self.session.delays.body_frames)
        self.latency_s.append((self.studio_now_ns() - body_ns) / 1e9)

    def studio_now_ns(self) -> int:
        """This machine's clock, corrected by the receiver's estimate of its offset from
        the bridge's studio clock (ns since the Unix epoch)."""
        offset_ms = self.session.status.clock_offset_ms
        return time.time_ns() - int((offset_ms or 0.0) * 1e6)

    def _live_outputs(self) -> list[ProgramOutput]:
        return [o for o in self.outputs if o.name not in self.failed_outputs]

    def _fail(self, output: ProgramOutput, error: Exception) -> None:
        reason = f"{type(error).__name__}: {error}"
        self.failed_outputs[output.name] = reason
        self.report(f"{self.name}: output {output.name} stopped ({reason}); the others go on")

    # -- the loop ----------------------------------------------------------------------
    def run(self, scene, seconds: float, should_stop: Callable[[], bool] | None = None) -> None:
        """Step for ``seconds`` of this machine's time: right after a frame when the
        studio clock has moved on (the newest due frame next), else at the next frame's
        target moment; a frame whose body is late is looked at again a moment later."""
        session = self.session
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (should_stop and should_stop()):
            self.step(scene)
            grid = session.frame_grid() if session.status.locked else None
            if grid is None:
                time.sleep(min(0.01, max(0.0, end - time.monotonic())))
                continue
            now_frame = grid.frame_at(self.studio_now_ns())
            if now_frame != session.frame_lock.last_frame:
                time.sleep(LATE_RETRY_S)  # behind, or a late body frame: look again now
                continue
            time.sleep(min(session.seconds_to_next_tick(scene), max(0.0, end - time.monotonic())))
        self._count_tail()

    def _count_tail(self) -> None:
        """At the end: frames due after the last one rendered were skipped. A frame is due
        once its start has passed and its body frame has arrived: after the stream stops,
        the studio clock runs on but nothing more is due."""
        session = self.session
        grid = session.frame_grid()
        if grid is None or self.last_frame is None or grid.rate != self.rate:
            return
        span = session.receiver.studio_span(session.primary.performer)
        last_due = grid.frame_at(self.studio_now_ns())
        if span is not None:
            body_frames = session.delays.body_frames
            while last_due > self.last_frame and grid.instant_ns(last_due, body_frames) > span[1]:
                last_due -= 1
        for missed in range(self.last_frame + 1, last_due + 1):
            self._pass(missed, grid.rate, due=missed % self.every == 0)

    def close(self) -> None:
        """Finish every output (the video is encoded here); a failure is reported and
        kept, and the other outputs still close."""
        for output in self._live_outputs():
            try:
                output.close()
            except Exception as error:
                self._fail(output, error)
        self._send_status()
        if self._status_socket is not None:
            self._status_socket.close()
            self._status_socket = None

    # -- what it reports ---------------------------------------------------------------
    def figures(self) -> dict:
        """Frames due, rendered and skipped, the stage costs and the latency (ms), the
        first and last timecode rendered, the outputs and the session's link figures."""
        rate = self.rate

        def label(frame: int | None) -> str | None:
            return str(Timecode(frame, rate)) if frame is not None and rate else None

        stats = self.session.receiver.stats()
        lock = self.session.frame_lock_stats()
        return {
            "node": self.name,
            "frames_due": self.due,
            "frames_rendered": self.rendered,
            "frames_skipped": self.skipped,
            "first_timecode": label(self.first_frame),
            "last_timecode": label(self.last_rendered),
            "timecode_rate": rate.spelling if rate else None,
            "stages_ms": {name: stage.summary_ms() for name, stage in self.stages.items()},
            "latency_ms": _quantiles_ms(self.latency_s),
            "outputs": {o.name: self.failed_outputs.get(o.name, "ok") for o in self.outputs},
            "frames_received": stats.received,
            "frames_lost": stats.lost,
            "frames_late": self.session.status.late,
            "lock_restarts": lock.restarts,
            "clock_offset_ms": stats.studio_clock_offset_ms,
            "control": self.session.status.control,
            "state": self.session.status.state,
            "message": self.session.status.message,
        }

    def _maybe_send_status(self) -> None:
        now = time.monotonic_ns()
        if self._status_socket is not None and now >= self._next_status_ns:
            self._next_status_ns = now + STATUS_EVERY_NS
            self._send_status()

    def _send_status(self) -> None:
        if self._status_socket is None:
            return
        message = {"format": NODE_STATUS_FORMAT, "version": NODE_STATUS_VERSION}
        message.update(self.figures())
        # Best effort: nobody listening, or the network down, costs the node nothing.
        with contextlib.suppress(OSError):
            self._status_socket.sendto(json.dumps(message).encode(), self._status_to)
