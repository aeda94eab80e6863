"""The ``lucy`` command: headless Blender-side jobs (build the rig, bake, calibrate, render).

It boots the bpy module with a private, temporary Blender user directory (so a user's
own preferences and add-ons cannot change the result), loads this checkout as an
extension exactly as Blender would, and runs the job from the loaded extension.
``lucy takes`` (list takes, write their OpenTimelineIO timeline) needs no Blender and
boots none.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .core.methods import DriveTarget, RetargetMethod


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the argument, what was wrong, the form expected
    (argparse's own prints the usage first; a bad input is one line here, exit 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _seconds(text: str) -> float:
    """``--seconds`` / ``--hold``: a finite number of seconds > 0 (nan, inf, 0 and
    negative numbers would run for no time, or for ever, and say nothing)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number; expected seconds > 0, e.g. 10"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number of seconds > 0")
    return value


def _samples(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 4096:
        raise argparse.ArgumentTypeError(f"{text}: EEVEE samples must be 1 to 4096")
    return value


def _every(text: str) -> int:
    """``--every K``: 1 or more studio frames."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number of frames") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: expected 1 or more frames")
    return value


def _performer(text: str) -> int:
    """``--performer ID``: a performer id of the take's cast, 0..254."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a performer id 0..254") from None
    if not 0 <= value <= 254:
        raise argparse.ArgumentTypeError(f"{text}: expected a performer id 0..254")
    return value


def parse_bind(text: str) -> tuple[int, str]:
    """``--bind PERFORMER=ARMATURE``: (performer id, armature object name), e.g. ``1=Ben``."""
    form = "expected PERFORMER=ARMATURE (a performer id 0..254 = an armature object's name)"
    who, equals, name = text.partition("=")
    if not equals or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: {form}, e.g. 1=Ben")
    try:
        return _performer(who.strip()), name
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: {form}, e.g. 1=Ben") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="lucy", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    build = sub.add_parser("build-rig", help="build the Lucy rig into a new .blend file")
    build.add_argument("--out", required=True, type=Path, help="output FILE.blend")
    render = sub.add_parser("render", help="render a .blend with the keying setup")
    render.add_argument("blend", type=Path, help="the .blend file to render")
    render.add_argument("--out", type=Path, help="output directory for PNGs")
    render.add_argument(
        "--video", type=Path, help="also (or only) render the frames to this FILE.mp4 (H.264)"
    )
    render.add_argument(
        "--frames", default=None, help="frames A:B or A:B:STEP (default: the scene's range)"
    )
    render.add_argument("--resolution", default="1920x1080", help="WxH pixels (default 1920x1080)")
    render.add_argument(
        "--transparent", action="store_true", help="transparent film instead of key blue"
    )
    render.add_argument(
        "--samples", type=_samples, default=16, help="EEVEE samples per pixel (default 16)"
    )
    bake = sub.add_parser("bake", help="bake a take into an action on Lucy's rig")
    bake.add_argument("take", type=Path, help="the take file (lucy-bridge record)")
    bake.add_argument("--out", required=True, type=Path, help="output OUT.blend")
    bake.add_argument(
        "--rig", type=Path, help="bake onto the rig in this .blend (default: build Lucy)"
    )
    bake.add_argument(
        "--method",
        choices=[m.value for m in RetargetMethod],
        default=RetargetMethod.TABLES.value,
        help="correspondence tables (default) or the naive joint-angle copy",
    )
    bake.add_argument(
        "--target",
        choices=[t.value for t in DriveTarget],
        default=DriveTarget.AUTO.value,
        help="auto (default): the rig's own IK controls where it has them, else its FK "
        "bones; ik: the IK controls; fk: every bone's rotation",
    )
    bake.add_argument(
        "--armature",
        metavar="NAME",
        help="the armature object in --rig's file to bake onto (needed when it has several)",
    )
    bake.add_argument(
        "--no-check",
        dest="check",
        action="store_false",
        help="keep the bake even when its mapped bones do not move with the take (the check "
        "after the bake fails it otherwise, exit 1, nothing saved)",
    )
    bake.add_argument(
        "--fps",
        type=float,
        help="scene frame rate (default: the take's timecode rate, else the scene's, 30)",
    )
    bake.add_argument(
        "--start-frame",
        type=int,
        help="frame of the first key (default: the take's first timecode frame when the "
        "rate is the timecode's, else 1)",
    )
    bake.add_argument("--tables", type=Path, help="correspondence tables JSON to use")
    bake.add_argument(
        "--profile", type=Path, help="performer profile JSON (default: the take's calibration)"
    )
    bake.add_argument("--nla", action="store_true", help="also push the take to an NLA strip")
    bake.add_argument(
        "--performer",
        type=_performer,
        help="the performer (an id of the take's cast) baked onto the rig (default 0)",
    )
    bake.add_argument(
        "--bind",
        type=parse_bind,
        action="append",
        default=[],
        metavar="PERFORMER=ARMATURE",
        help="bake that performer onto the armature of that name in --rig's file, its own "
        "action; repeat for several rigs from one take (the camera is keyed once)",
    )
    calibrate = sub.add_parser(
        "calibrate", help="calibrate the performer of a calibration take into a profile"
    )
    calibrate.add_argument("take", type=Path, help="the calibration take (lucy-bridge record)")
    calibrate.add_argument("--out", required=True, type=Path, help="output PERFORMER.json")
    calibrate.add_argument(
        "--mounting",
        type=Path,
        help="a performer profile JSON whose sensor position offsets to use (default: "
        "the sensors sit on their attention points)",
    )
    calibrate.add_argument(
        "--hold",
        type=_seconds,
        default=0.5,
        help="seconds each pose is held at least (default 0.5)",
    )
    calibrate.add_argument(
        "--name", help="the performer's name (default: the take's cast's, else the take's)"
    )
    calibrate.add_argument(
        "--performer",
        type=_performer,
        default=0,
        help="the performer (an id of the take's cast) to calibrate (default 0)",
    )
    _add_live(sub)
    _add_render_node(sub)
    _add_nodes(sub)
    _add_takes(sub)
    bake.add_argument(
        "--bone-map",
        type=Path,
        help="bone-map preset JSON, or the .vrm/.glb/.gltf the rig was imported from (its "
        "VRM humanoid), for the rig (default: stored on the rig, else detected)",
    )
    return parser


def _add_live_session_options(parser) -> None:
    """What ``lucy live`` and ``lucy render-node`` share: the live session's method and
    drive target, and the pose log that lets two machines be compared frame by frame."""
    parser.add_argument(
        "--pose-log",
        type=Path,
        help="write every studio frame shown (frame, performer, bone heads) as .npz",
    )
    parser.add_argument(
        "--method", choices=[m.value for m in RetargetMethod], default=RetargetMethod.TABLES.value
    )
    parser.add_argument(
        "--target",
        choices=[t.value for t in DriveTarget],
        default=DriveTarget.AUTO.value,
        help="auto (default): the rig's own IK controls where it has them, else FK",
    )
    parser.add_argument(
        "--armature",
        metavar="NAME",
        help="the armature object in --rig's file to drive (needed when it has several)",
    )


def _add_live(sub) -> None:
    """``lucy live``'s arguments."""
    live = sub.add_parser("live", help="drive Lucy live from the bridge's UDP stream, headless")
    live.add_argument("--source", required=True, help="udp://HOST:PORT the bridge sends to")
    live.add_argument(
        "--profile",
        type=Path,
        help="performer profile JSON (default: the one the bridge announces for a virtual "
        "performer)",
    )
    live.add_argument("--rig", type=Path, help="the rig's .blend (default: build Lucy)")
    live.add_argument("--seconds", type=_seconds, default=10.0, help="how long (default 10)")
    live.add_argument("--record", type=Path, help="record the received take to this file")
    live.add_argument("--summary", type=Path, help="write the session's summary as JSON")
    _add_live_session_options(live)
    live.add_argument(
        "--control",
        metavar="udp://HOST_OR_GROUP:PORT",
        help="publish this session's tables, profiles, delays, lens, method and target to "
        "render nodes (the control channel; a multicast group reaches every node)",
    )


def _add_render_node(sub) -> None:
    """``lucy render-node``'s arguments."""
    node = sub.add_parser(
        "render-node",
        help="render the live stream's program picture (fill and key) at the studio frame "
        "rate, headless, to frames, a video with alpha or NDI",
    )
    node.add_argument(
        "--source", required=True, help="udp://HOST_OR_GROUP:PORT the bridge sends to"
    )
    node.add_argument("--rig", type=Path, help="the rig's .blend (default: build Lucy)")
    node.add_argument("--profile", type=Path, help="performer profile JSON")
    node.add_argument("--camera", help="the camera to render through (default: the studio one)")
    node.add_argument("--engine", choices=["workbench", "eevee"], default="workbench")
    node.add_argument("--resolution", default="480x270", help="WxH pixels (default 480x270)")
    node.add_argument("--samples", type=_samples, default=1, help="EEVEE samples (default 1)")
    node.add_argument("--background", choices=["transparent", "key-blue"], default="transparent")
    node.add_argument("--format", choices=["png", "exr"], default="png", help="--out frames")
    node.add_argument("--out", type=Path, help="folder for the frames, named by timecode")
    node.add_argument("--video", type=Path, help="the program video with alpha (.mov)")
    node.add_argument("--ndi", metavar="NAME", help="send NDI with alpha (lucy-live[ndi])")
    node.add_argument("--seconds", type=_seconds, default=10.0, help="how long (default 10)")
    node.add_argument("--summary", type=Path, help="write the node's figures as JSON")
    node.add_argument(
        "--control", help="udp://HOST_OR_GROUP:PORT of the operator's control channel"
    )
    node.add_argument(
        "--control-source", help="HOST or HOST:PORT: the only operator whose control is applied"
    )
    node.add_argument("--status-to", metavar="HOST:PORT", help="where the status datagram goes")
    node.add_argument("--name", default="render-node", help="the node's name in its status")
    node.add_argument(
        "--every",
        type=_every,
        default=1,
        metavar="K",
        help="render the studio frames whose count is a multiple of K (default 1: all)",
    )
    _add_live_session_options(node)


def _render_node(ext, commands, args) -> None:
    """Run ``lucy render-node`` from the loaded extension."""
    node = importlib.import_module(f"{ext.__name__}.addon.render_node_command")
    program = importlib.import_module(f"{ext.__name__}.addon.blender.program_render")
    options = program.ProgramOptions(
        engine=args.engine,
        resolution=commands.parse_resolution(args.resolution),
        background=args.background,
        samples=args.samples,
        file_format="OPEN_EXR" if args.format == "exr" else "PNG",
    )
    node.render_node_file(
        args.source,
        rig=args.rig,
        profile=args.profile,
        camera=args.camera,
        options=options,
        out=args.out,
        video=args.video,
        ndi=args.ndi,
        seconds=args.seconds,
        summary_json=args.summary,
        control=args.control,
        control_source=args.control_source,
        status_to=args.status_to,
        pose_log=args.pose_log,
        name=args.name,
        every=args.every,
        method=args.method,
        target=args.target,
        armature=args.armature,
    )


def _add_nodes(sub) -> None:
    """``lucy nodes``'s arguments."""
    nodes = sub.add_parser(
        "nodes", help="the render nodes' status side by side (frames due, rendered, skipped)"
    )
    nodes.add_argument(
        "--listen",
        default="udp://127.0.0.1:47477",
        help="udp://HOST_OR_GROUP:PORT the nodes send their status to (their --status-to; "
        "default udp://127.0.0.1:47477)",
    )
    nodes.add_argument("--seconds", type=_seconds, default=2.0, help="how long to listen")
    nodes.add_argument("--json", action="store_true", help="each node's status as JSON")


def nodes_command(args) -> int:
    """``lucy nodes``: listen, then print the nodes side by side (exit 1 when none was
    heard, 2 on a bad URL or a port that cannot be bound)."""
    from ..common import urls
    from .program.node_status import format_board, listen

    form = "udp://HOST_OR_GROUP:PORT (where the nodes send their status)"
    try:
        where = urls.udp_listen(args.listen, form)
        address = "" if where.group else where.host
        board = listen(where.port, group=where.group, address=address, seconds=args.seconds)
    except (ValueError, OSError) as error:
        print(f"lucy nodes: error: {error}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(list(board.nodes.values()), indent=1))
    else:
        print(format_board(board))
    return 0 if board.nodes else 1


def _add_takes(sub) -> None:
    """``lucy takes``'s arguments."""
    takes = sub.add_parser(
        "takes",
        help="list takes (timecode, frames, performers); --otio writes their timeline",
    )
    takes.add_argument(
        "paths", nargs="+", type=Path, metavar="PATH", help="take files or folders of .take files"
    )
    takes.add_argument("--json", action="store_true", help="a JSON list instead of the table")
    takes.add_argument(
        "--otio",
        type=Path,
        metavar="FILE.otio",
        help="also write an OpenTimelineIO timeline of the takes, placed at their timecodes",
    )


def _output_folders(args) -> list[tuple[str, Path, Path]]:
    """(option, value, folder that must be writable) for each output the command asks
    for: a directory option is its own folder, a file option its parent."""
    directories = {"render": ("out",), "render-node": ("out",)}.get(args.command, ())
    outputs = []
    for option in ("out", "video", "record", "summary", "otio"):
        value = getattr(args, option, None)
        if value is not None:
            folder = value if option in directories else value.parent
            outputs.append((f"--{option}", value, folder))
    return outputs


def _output_folder_or_error(args) -> str | None:
    """Make the outputs' folders now, before Blender boots and the work is done: an
    output that cannot be written is an error after a full bake otherwise."""
    for option, value, folder in _output_folders(args):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            return f"{option} {value}: cannot create the folder {folder}: {error.strerror}"
        if not folder.is_dir():
            return f"{option} {value}: {folder} is not a folder"
        if not os.access(folder, os.W_OK | os.X_OK):
            return f"{option} {value}: the folder {folder} is not writable"
    return None


def takes_command(args) -> int:
    """``lucy takes``: the table (or ``--json`` list) of the takes on stdout, each path
    that is not a usable take named on stderr; with ``--otio`` the timeline, written only
    when every take can go on it. Exit status 0; 1 when a path was not a usable take (the
    rest listed); 2 when the timeline was refused (nothing written)."""
    from .take_list import TakeProblem, format_table, list_takes

    entries = list_takes(args.paths)
    problems = [e for e in entries if isinstance(e, TakeProblem)]
    takes = [e for e in entries if not isinstance(e, TakeProblem)]
    if args.json:
        print(json.dumps([e.to_json() for e in entries], indent=1))
    elif takes:
        print(format_table(takes))
    for problem in problems:
        print(f"lucy takes: error: {problem.error}", file=sys.stderr)
    if args.otio is None:
        return 1 if problems else 0
    from .timeline_export import TimelineError, write_timeline

    try:
        if problems:
            raise TimelineError(f"{len(problems)} path(s) above are not usable takes")
        timeline = write_timeline(takes, args.otio)
    except TimelineError as error:
        print(f"lucy takes: error: --otio {args.otio} not written: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"lucy takes: error: --otio {args.otio}: {error.strerror}", file=sys.stderr)
        return 2
    start = timeline.global_start_time
    rate = takes[0].rate
    label = start.to_timecode(start.rate, rate.drop_frame)
    print(
        f"wrote {args.otio}: {len(takes)} clip(s) on {len(timeline.tracks)} track(s) from "
        f"{label} at {rate}",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0


def os_error_text(error: OSError) -> str:
    """One line for an ``OSError``: ``FILE: reason`` when it names a file, else its reason
    (an error raised with a message of ours, a busy port, has no ``strerror``; one with
    neither is named by its type), never an empty field or ``None``."""
    reason = error.strerror or str(error) or type(error).__name__
    return f"{error.filename}: {reason}" if error.filename else reason


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    problem = _output_folder_or_error(args)
    if problem is not None:
        print(f"lucy {args.command}: error: {problem}", file=sys.stderr)
        return 2
    if args.command == "takes":
        return takes_command(args)
    if args.command == "nodes":
        return nodes_command(args)
    user_dir = tempfile.mkdtemp(prefix="lucy-blender-user-")
    os.environ["BLENDER_USER_RESOURCES"] = user_dir  # read by bpy at import
    try:
        from .blender.extension_loader import load_checkout_as_extension

        ext = load_checkout_as_extension()
        commands = importlib.import_module(f"{ext.__name__}.addon.commands")
        if args.command == "build-rig":
            commands.build_rig_file(args.out)
        elif args.command == "render":
            frames = commands.parse_frames(args.frames) if args.frames else None
            commands.render_file(
                args.blend,
                args.out,
                frames=frames,
                resolution=commands.parse_resolution(args.resolution),
                transparent=args.transparent,
                video=args.video,
                samples=args.samples,
            )
        elif args.command == "bake":
            commands.bake_file(
                args.take,
                args.out,
                rig=args.rig,
                method=args.method,
                target=args.target,
                fps=args.fps,
                tables=args.tables,
                profile=args.profile,
                nla_strip=args.nla,
                bone_map=args.bone_map,
                start_frame=args.start_frame,
                performer=args.performer,
                binds=args.bind,
                armature=args.armature,
                check=args.check,
            )
        elif args.command == "calibrate":
            commands.calibrate_file(
                args.take,
                args.out,
                mounting=args.mounting,
                hold_s=args.hold,
                name=args.name,
                performer=args.performer,
            )
        elif args.command == "live":
            commands.live_file(
                args.source,
                args.profile,
                rig=args.rig,
                seconds=args.seconds,
                record=args.record,
                method=args.method,
                target=args.target,
                summary_json=args.summary,
                pose_log=args.pose_log,
                control=args.control,
                armature=args.armature,
            )
        elif args.command == "render-node":
            _render_node(ext, commands, args)
        return 0
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"lucy {args.command}: error: {exc}", file=sys.stderr)
        # A bake that ran and whose result is wrong (the extension's BakeCheckError, a
        # class of the loaded extension, so known by name) is a failure, not a bad argument.
        return 1 if type(exc).__name__ == "BakeCheckError" else 2
    except OSError as exc:
        print(f"lucy {args.command}: error: {os_error_text(exc)}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(user_dir, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
