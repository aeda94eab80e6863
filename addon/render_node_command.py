"""``lucy render-node``: a headless Blender that renders the program picture of the live
stream, each studio frame through the studio camera, to frames named by timecode, a
video with alpha and NDI (see :mod:`.blender.render_node`).

The operator's session drives what the picture shows over the control channel
(``--control``); the node only renders.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import tempfile
from pathlib import Path

import bpy

from ..common import urls
from ..common.timecode import Rate, Timecode
from ..rigs.build_lucy import build_lucy_rig
from .blender.program_render import ProgramOptions, ProgramRenderer, setup_program_render
from .blender.render_node import FrameFiles, RenderNode, StopOnSignal, frame_file_name
from .blender.report import Report
from .blender.report import print_report as _print_report
from .core.methods import DriveTarget, RetargetMethod
from .live.frame_lock import RENDER_NODE_CATCH_UP

NODE_HISTORY_S = 12.0  # seconds of frames kept: RENDER_NODE_CATCH_UP frames at 50 fps
SOURCE_FORM = "udp://HOST_OR_GROUP:PORT (the bridge's frames, e.g. udp://239.255.76.67:47474)"


def parse_source(text: str, form: str = SOURCE_FORM) -> urls.UdpListen:
    """``udp://HOST:PORT``; a multicast HOST is joined (:func:`..common.urls.udp_listen`)."""
    return urls.udp_listen(text, form)


def open_node_scene(rig: Path | None, camera: str | None) -> bpy.types.Scene:
    """The rig's file (or Lucy built, when none), its armature first. ``camera``, when
    named, must be a camera of the file: the error names the ones it has."""
    if rig is not None:
        if not Path(rig).is_file():
            raise FileNotFoundError(f"{rig}: no such rig file")
        bpy.ops.wm.open_mainfile(filepath=str(Path(rig).resolve()))
    else:
        bpy.ops.wm.read_homefile(use_empty=True)
        build_lucy_rig(bpy.context.scene)
    scene = bpy.context.scene
    if not any(o.type == "ARMATURE" for o in scene.objects):
        raise ValueError(f"{rig}: the file has no armature to drive")
    if camera is not None:
        cameras = sorted(o.name for o in bpy.data.objects if o.type == "CAMERA")
        if camera not in cameras:
            have = ", ".join(repr(c) for c in cameras) or "none"
            where = rig or "Lucy's scene"
            raise ValueError(f"{where}: no camera named {camera!r} (its cameras: {have})")
    return scene


class VideoOutput:
    """The program video: the frames (``frames``' files, each skipped frame held) encoded
    at close into a QuickTime with alpha (:func:`.blender.program_video.write_program_video`).
    When the node keeps no frame folder of its own, they go to a temporary folder beside
    the video, removed once it is written."""

    name = "video"

    def __init__(self, path: Path, frames: FrameFiles, temporary: Path | None, report: Report):
        self.path = Path(path)
        self.frames = frames
        self.temporary = temporary
        self.report = report
        self.rate: Rate | None = None
        self.first_frame: int | None = None

    def put(self, renderer, frame: int, rate: Rate) -> None:
        self.rate = rate
        if self.first_frame is None:
            self.first_frame = frame

    def held(self, frame: int, rate: Rate) -> None:
        pass

    def close(self) -> None:
        from .blender.program_video import write_program_video

        try:
            if self.frames.shown and self.rate is not None:
                start = Timecode(self.first_frame, self.rate)
                write_program_video(
                    self.frames.shown, self.rate, self.path, self.report, start=start
                )
                self.report("INFO", f"program video: {self.path} ({len(self.frames.shown)} frames)")
            else:
                self.report("WARNING", f"program video: no frame rendered, {self.path} not written")
        finally:
            if self.temporary is not None:
                shutil.rmtree(self.temporary, ignore_errors=True)


class NdiOutput:
    """Each rendered frame sent as NDI with alpha (the optional extra ``lucy-live[ndi]``)."""

    name = "ndi"

    def __init__(self, ndi_name: str, resolution: tuple[int, int]) -> None:
        self.ndi_name = ndi_name
        self.resolution = resolution
        self.sender = None

    def put(self, renderer, frame: int, rate: Rate) -> None:
        from .program.ndi import NdiSender

        if self.sender is None:
            self.sender = NdiSender(self.ndi_name, *self.resolution, rate)
        self.sender.send(renderer.pixels(), frame)

    def held(self, frame: int, rate: Rate) -> None:
        pass

    def close(self) -> None:
        if self.sender is not None:
            self.sender.close()


def check_ndi_available() -> None:
    """Raise :class:`.program.ndi.NdiUnavailable` (one line naming the extra) at once,
    before the node starts, when the NDI library is missing."""
    from .program.ndi import require_ndi

    require_ndi()


def _outputs(out, video, ndi, options: ProgramOptions, report: Report) -> list:
    outputs = []
    suffix = ".exr" if options.file_format == "OPEN_EXR" else ".png"
    frames = None
    if out is not None:
        frames = FrameFiles(Path(out), suffix)
        outputs.append(frames)
    if video is not None:
        video = Path(video)
        if video.suffix.lower() != ".mov":
            raise ValueError(f"{video}: the program video is a QuickTime file (.mov)")
        if not video.parent.is_dir():
            raise FileNotFoundError(f"{video.parent}: no such folder for the video")
        temporary = None
        if frames is None:
            temporary = Path(tempfile.mkdtemp(prefix=video.stem + ".frames-", dir=video.parent))
            frames = FrameFiles(temporary, ".png", name="video frames")
            outputs.append(frames)
        outputs.append(VideoOutput(video, frames, temporary, report))
    if ndi is not None:
        check_ndi_available()
        outputs.append(NdiOutput(ndi, options.resolution))
    return outputs


def render_node_file(
    source: str,
    *,
    rig: Path | None = None,
    profile: Path | None = None,
    camera: str | None = None,
    options: ProgramOptions | None = None,
    out: Path | None = None,
    video: Path | None = None,
    ndi: str | None = None,
    seconds: float = 10.0,
    summary_json: Path | None = None,
    control: str | None = None,
    control_source: str | None = None,
    status_to: str | None = None,
    pose_log: Path | None = None,
    name: str = "render-node",
    every: int = 1,
    method: RetargetMethod | str = RetargetMethod.TABLES,
    target: DriveTarget | str = DriveTarget.AUTO,
    report: Report = _print_report,
    armature: str | None = None,
) -> dict:
    """Run a render node for ``seconds`` (see the module docstring); returns its figures
    (also written to ``summary_json``). Errors before the node starts (a bad URL, a busy
    port, a camera the file lacks, NDI missing, an armature it lacks or several and none
    named by ``armature``) raise with one line naming the cause."""
    from .blender.live_session import LiveSession
    from .commands import PoseLog, pick_armature
    from .core.profile import PerformerProfile

    options = options or ProgramOptions()
    frames_source = parse_source(source)
    scene = open_node_scene(rig, camera)
    arm = pick_armature(scene, armature, rig or "Lucy's scene")
    setup_program_render(scene, options)
    outputs = _outputs(out, video, ndi, options, report)
    session = LiveSession(
        arm.name,
        PerformerProfile.load(profile) if profile is not None else None,
        port=frames_source.port,
        address=frames_source.host,
        multicast_group=frames_source.group,
        method=method,
        target=target,
        camera_name=camera,
        # Every frame not rendered is still solved, from a history long enough to cover
        # a slow render: the filters, and so the poses, match every other node's.
        catch_up_frames=RENDER_NODE_CATCH_UP,
        history_s=NODE_HISTORY_S,
    )
    renderer = ProgramRenderer(scene.name, options)
    # One render before listening: the engine's start-up and its shaders are paid here,
    # not by the first frame due.
    renderer.render()
    try:
        session.control = _control_listener(control, control_source)
        session.start()
        poses = PoseLog(pose_log, session) if pose_log is not None else None
        node = RenderNode(
            session,
            renderer,
            outputs,
            name=name,
            status_to=_status_target(status_to, control, frames_source),
            report=lambda line: report("WARNING", line),
            every=every,
        )
        try:
            with StopOnSignal() as stop:
                node.run(scene, seconds, should_stop=stop.__bool__)
        finally:
            node.close()
            if poses is not None:
                poses.write()
        control_stats = session.control.stats() if session.control is not None else None
    finally:
        session.stop()  # closes the control listener too
    figures = node.figures()
    if control_stats is not None:
        figures["control_counts"] = dataclasses.asdict(control_stats)
        figures["control_log"] = list(session.control_log)
    if summary_json is not None:
        Path(summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(summary_json).write_text(json.dumps(figures, indent=1))
    report(
        "INFO",
        f"{name}: frames due {figures['frames_due']}, rendered {figures['frames_rendered']}, "
        f"skipped {figures['frames_skipped']}; {figures['first_timecode']} to "
        f"{figures['last_timecode']} at {figures['timecode_rate']}; latency median "
        f"{figures['latency_ms']['median']} ms",
    )
    return figures


def _status_target(status_to: str | None, control: str | None, frames: urls.UdpListen):
    """Where the node's status goes: ``--status-to HOST:PORT``, else the control group's
    port + 1 (the operator listens there), else the frames' host's port + 2 on loopback."""
    if status_to is not None:
        return urls.host_port(status_to, "--status-to HOST:PORT such as 127.0.0.1:47477")
    if control is not None:
        channel = parse_source(control)
        return (channel.group or channel.host or "127.0.0.1", channel.port + 1)
    return ("127.0.0.1", frames.port + 3)


def _control_listener(control: str | None, control_source: str | None):
    """The control channel's listener (a node's session applies its newest state before
    each tick: :mod:`.blender.live_control`), or None: the node renders with its own
    file's settings."""
    if control is None:
        return None
    from .program.control import ControlListener

    channel = parse_source(control, "udp://HOST_OR_GROUP:PORT (the operator's control channel)")
    return ControlListener(
        channel.port, address=channel.host, multicast_group=channel.group, source=control_source
    ).start()


__all__ = ["frame_file_name", "parse_source", "render_node_file"]
