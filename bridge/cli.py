"""``lucy-bridge``: run the studio, record and replay takes, watch it live, emulate devices.

Every subcommand has ``--help``. Exit codes: 0 done, 1 runtime failure, 2 bad usage or bad
configuration (reported before anything starts).
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import re
import signal
import socket
import sys
import threading
import time
from pathlib import Path

from ..common import take as takes
from ..common import urls, wire
from ..common.body import BODY_POINTS
from ..common.timecode import RATE_FORMS, TIMECODE_FORM, Rate, Timecode, TimecodeError
from . import config as studio_config
from . import motion as motion_urls
from . import registry, studio_clock
from .emulators.base import RATE_FORM, emulator_rate
from .emulators.faults import Faults
from .emulators.pty_link import LinkError, PtyLink
from .placement import Placement, parse_triple
from .registry import EMULATED_DEVICES
from .text import printable
from .transports import TransportError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the argument, what was wrong, the form expected."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {printable(message)} (see {self.prog} --help)\n")


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a UDP port 1..65535") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a UDP port 1..65535")
    return value


def _status_port(text: str) -> int:
    value = _port(text)
    if value == 65535:
        raise argparse.ArgumentTypeError("65535: the status port is PORT + 1; expected 1..65534")
    return value


def _ip(text: str) -> str:
    try:
        ipaddress.ip_address(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an IP address (such as 127.0.0.1 or 239.255.76.67)"
        ) from None
    return text


def _host(text: str) -> str:
    try:
        socket.getaddrinfo(text, None, type=socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError):
        raise argparse.ArgumentTypeError(
            f"{text!r} does not resolve; expected an IP address or a host name"
        ) from None
    return text


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number >= 0")
    return value


def _positive(text: str) -> float:
    value = _non_negative(text)
    if value == 0:
        raise argparse.ArgumentTypeError(f"{text} must be a number > 0")
    return value


def _emulator_rate(text: str) -> float:
    """``emulate --rate``: records (or cycles) per second, finite, > 0, not a flood."""
    try:
        return emulator_rate(float(text), 0.0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected {RATE_FORM}") from None


def _timecode_rate(text: str) -> str:
    """``--timecode-rate``: one of the ten rates' spellings (kept as text: a bare 29.97
    or 59.94 takes drop-frame from ``--timecode-start``'s ``;``)."""
    try:
        Rate.parse(text)
    except TimecodeError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a timecode rate; expected one of {RATE_FORMS}"
        ) from None
    return text


def _timecode_label(text: str) -> str:
    """``--timecode-start``: a label ``HH:MM:SS:FF`` (``;FF`` for drop-frame) within a
    day (hours 00..23, minutes and seconds 00..59); its frames are checked against the
    rate once the rate is known."""
    match = re.fullmatch(r"([0-9]{2}):([0-9]{2}):([0-9]{2})[:;]([0-9]{2})", text)
    if match is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not a timecode; expected {TIMECODE_FORM}")
    hh, mm, ss = (int(v) for v in match.groups()[:3])
    if hh > 23 or mm > 59 or ss > 59:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not in a day; expected HH 00..23, MM and SS 00..59 in {TIMECODE_FORM}"
        )
    return text


def _slate(text: str) -> str:
    try:
        return takes.check_slate(text)
    except takes.TakeError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _add_clock_flags(command) -> None:
    """The studio clock's and the take name's flags (``run`` and ``record``)."""
    command.add_argument(
        "--timecode-rate",
        type=_timecode_rate,
        metavar="RATE",
        help=f"timecode rate, overriding the config's [timecode] rate ({RATE_FORMS})",
    )
    command.add_argument(
        "--timecode-start",
        type=_timecode_label,
        metavar="HH:MM:SS:FF",
        help="free-run the timecode from this label (';' before FF for drop-frame), "
        "overriding the config's [timecode] source and start",
    )
    command.add_argument(
        "--slate",
        type=_slate,
        default="take",
        help="the name a take file starts with when a folder (or nothing) is given: "
        "SLATE_HH-MM-SS-FF.take at the take's timecode (default: take)",
    )


def _parser() -> argparse.ArgumentParser:
    """The ``lucy-bridge`` command line: one stage per subcommand."""
    parser = _Parser(
        prog="lucy-bridge",
        description="The Lucy Live bridge: studio devices -> frames over UDP -> Blender.",
    )
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )
    _add_run(sub)
    _add_record(sub)
    _add_replay(sub)
    _add_dump(sub)
    _add_monitor(sub)
    _add_emulate(sub)
    _add_profile(sub)
    return parser


SOURCE_HELP = (
    "a device or performer URL, e.g. sim://clap?speed=max; given more than once, one "
    "performer per URL (ids in order; a camera URL is the studio's camera)"
)


def _add_sources(command) -> None:
    """``--config FILE`` or ``--source URL`` (repeatable): the studio of ``run``, ``record``."""
    source = command.add_mutually_exclusive_group(required=True)
    source.add_argument("--config", help="studio config (TOML)")
    source.add_argument("--source", metavar="URL", action="append", help=SOURCE_HELP)


def _add_run(sub) -> None:
    """``run``: stream a studio config."""
    run = sub.add_parser(
        "run",
        help="read the studio's devices and stream frames",
        description="Read every device of a studio config (or of --source URLs) and stream "
        "frames, one per performer each cycle.",
    )
    _add_sources(run)
    run.add_argument(
        "--record",
        metavar="TAKE",
        help="also record a take to this new file, or to a new file named by --slate and "
        "timecode in this existing folder",
    )
    run.add_argument("--seconds", type=_positive, help="stop after this many seconds")
    run.add_argument(
        "--emulate",
        action="store_true",
        help="also start the emulators in the config's [device.emulate] tables",
    )
    run.add_argument(
        "--emulate-motion",
        metavar="URL",
        help="with --emulate: the performer every emulated device follows instead of its "
        "table's (the camera keeps its own)",
    )
    _add_clock_flags(run)


def _add_record(sub) -> None:
    """``record``: a take from a config or one source URL."""
    record = sub.add_parser(
        "record",
        help="record a take (also streams it)",
        description="Record a take from a studio config or --source URLs.",
    )
    _add_sources(record)
    record.add_argument(
        "--out",
        metavar="TAKE",
        help="take file to create, or an existing folder to create it in, named "
        "SLATE_HH-MM-SS-FF.take by --slate and the take's timecode (default: the current "
        "folder)",
    )
    record.add_argument("--seconds", type=_positive, help="stop after this many seconds of capture")
    record.add_argument(
        "--quiet-network", action="store_true", help="record only, send no datagrams"
    )
    record.add_argument(
        "--emulate",
        action="store_true",
        help="also start the emulators in the config's [device.emulate] tables",
    )
    record.add_argument(
        "--emulate-motion",
        metavar="URL",
        help="with --emulate: the performer every emulated device follows instead of its "
        "table's (the camera keeps its own), e.g. sim://calibration?speed=1&mount=points",
    )
    _add_clock_flags(record)


def _add_replay(sub) -> None:
    """``replay``: stream a take again."""
    replay = sub.add_parser("replay", help="stream a take again at its own timing")
    replay.add_argument("take", metavar="TAKE")
    replay.add_argument("--address", type=_host, default="127.0.0.1")
    replay.add_argument("--port", type=_port, default=wire.DEFAULT_PORT)
    replay.add_argument(
        "--speed",
        type=_non_negative,
        default=1.0,
        help="playback speed (1 = real time; 0 = as fast as possible)",
    )


def _add_dump(sub) -> None:
    """``dump``: a take as text or JSON Lines."""
    dump = sub.add_parser(
        "dump",
        help="print a take's header and frames",
        description="A take's header, one line per frame and a summary line (with the "
        "timecode range), as text or, with --json, as JSON Lines.",
    )
    dump.add_argument("take", metavar="TAKE")
    dump.add_argument(
        "--json",
        action="store_true",
        help="JSON Lines: a header line, one line per frame, a summary line",
    )


def _add_monitor(sub) -> None:
    """``monitor``: live rates and errors."""
    monitor = sub.add_parser("monitor", help="live rates, gaps, latency and errors")
    monitor.add_argument(
        "--address",
        type=_ip,
        default="127.0.0.1",
        help="address to listen on (a multicast group joins it)",
    )
    monitor.add_argument(
        "--port", type=_status_port, default=wire.DEFAULT_PORT, help="frames; status on PORT + 1"
    )
    monitor.add_argument("--seconds", type=_positive, help="stop after this many seconds")
    monitor.add_argument("--interval", type=_positive, default=1.0, help="seconds between lines")


def _add_emulate(sub) -> None:
    """``emulate``: a device on a pty or over UDP."""
    emulate = sub.add_parser(
        "emulate",
        help="behave as a device on a pty (or over UDP)",
        description="Create a pseudo-terminal linked at --link that speaks DEVICE's protocol "
        "(FreeD and VMC send UDP with --to), driven by --motion.",
    )
    emulate.add_argument(
        "device", choices=EMULATED_DEVICES, metavar="DEVICE", help=", ".join(EMULATED_DEVICES)
    )
    emulate.add_argument("--link", help="path to link the pty's device end at")
    emulate.add_argument("--to", metavar="HOST:PORT", help="UDP destination (freed, vmc)")
    emulate.add_argument("--motion", required=True, metavar="URL", help=motion_urls.MOTION_FORM)
    emulate.add_argument(
        "--points",
        help=f"body points the unit carries, in station order ({', '.join(BODY_POINTS)})",
    )
    emulate.add_argument(
        "--rate", type=_emulator_rate, help=f"records (or cycles) per second ({RATE_FORM})"
    )
    emulate.add_argument(
        "--transmitter",
        metavar="X,Y,Z[,W,QX,QY,QZ]",
        help="transmitter placement in the studio (metres, quaternion)",
    )
    emulate.add_argument("--noise", type=float, default=0.0, help="random bytes inserted, per byte")
    emulate.add_argument("--drop", type=float, default=0.0, help="bytes lost, per byte")
    emulate.add_argument("--truncate", type=float, default=0.0, help="records cut, per record")
    emulate.add_argument("--flip", type=float, default=0.0, help="one-bit flips, per byte")
    emulate.add_argument(
        "--vanish",
        type=_non_negative,
        default=0.0,
        metavar="SECONDS",
        help="the device disappears this long (first after --vanish-at)",
    )
    emulate.add_argument("--vanish-at", type=_non_negative, default=2.0, metavar="SECONDS")
    emulate.add_argument("--vanish-every", type=_non_negative, default=0.0, metavar="SECONDS")
    emulate.add_argument("--seed", type=int, default=0, help="fault injection seed")
    emulate.add_argument(
        "--seconds",
        type=_positive,
        help="stop this long after power-on (device time), whether or not a host starts the stream",
    )
    emulate.add_argument(
        "--bones",
        action="store_true",
        help="vmc: send humanoid Bone/Pos local poses instead of trackers",
    )


def _add_profile(sub) -> None:
    """``profile``: a virtual performer's profile."""
    profile = sub.add_parser(
        "profile",
        help="write a virtual performer's calibration as a performer profile (JSON)",
        description="Write the performer profile of a sim:// or bvh:// performer (body "
        "dimensions and sensor offsets, derived from its skeleton) as JSON, e.g. for "
        "`lucy bake --profile` on a take from an (emulated) hardware studio.",
    )
    profile.add_argument("url", metavar="URL", help="sim://MOTION?height=H... or bvh://FILE")
    profile.add_argument("--out", required=True, type=Path, help="profile JSON to write")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handler = {
        "run": cmd_run,
        "record": cmd_record,
        "replay": cmd_replay,
        "dump": cmd_dump,
        "monitor": cmd_monitor,
        "emulate": cmd_emulate,
        "profile": cmd_profile,
    }[args.command]
    try:
        return handler(args)
    except (
        studio_config.ConfigError,
        urls.UrlError,
        takes.TakeError,
        ValueError,
        LinkError,
        TransportError,
    ) as error:
        print(f"lucy-bridge {args.command}: {printable(error)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # `dump | head`: the reader has all it wanted. Point stdout at /dev/null so that
        # the interpreter's own flush at exit does not complain either.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        return 0


def _stop_on_signals(stop) -> None:
    def handler(signum, frame):
        stop()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, handler)


def start_emulators(studio, stop: threading.Event, motion: str | None = None) -> list:
    """Emulators for every device with an ``emulate`` table, running in threads.

    ``motion``: a performer URL every emulated performer device follows instead of its
    table's (the camera keeps its own)."""
    if motion is not None and motion_urls.is_camera(motion_urls.open_motion(motion)):
        raise ValueError(f"--emulate-motion {motion}: expected a performer, not the camera")
    made = []
    try:
        for device in studio.devices:
            spec = device.emulate
            if spec is None:
                continue
            if motion is not None and not motion_urls.is_camera(
                motion_urls.open_motion(spec["motion"])
            ):
                spec = {**spec, "motion": motion}
            made.append((device, spec, _emulator_for(device, spec)))
    except BaseException:
        # One link refused (say, the config names a real /dev/ttyUSB0): the links made
        # so far are this program's own, and go again; nothing else is touched.
        for _, _, emulator in made:
            link = getattr(emulator, "link", None)
            if link is not None:
                link.close()
        raise
    emulators = []
    for device, spec, emulator in made:
        emulator.motion_url = spec["motion"]
        thread = threading.Thread(
            target=emulator.run, args=(stop,), daemon=True, name=f"emulate-{device.name}"
        )
        thread.start()
        emulators.append((device.name, emulator, thread))
    return emulators


def _emulator_for(device, spec):
    """The emulator one ``[device.emulate]`` table asks for (its link made, not started)."""
    faults = Faults(
        noise=spec.get("noise", 0.0),
        drop=spec.get("drop", 0.0),
        truncate=spec.get("truncate", 0.0),
        flip=spec.get("flip", 0.0),
        vanish_s=spec.get("vanish", 0.0),
        vanish_at_s=spec.get("vanish_at", 2.0),
        vanish_every_s=spec.get("vanish_every", 0.0),
        seed=spec.get("seed", 0),
    )
    rate = spec.get("rate")
    try:
        emulator_rate(rate, 0.0)
    except ValueError:
        raise ValueError(f"{device.name}: emulate.rate = {rate!r}: expected {RATE_FORM}") from None
    return make_emulator(
        spec["device"],
        link=spec.get("link"),
        to=spec.get("to"),
        motion_url=spec["motion"],
        points=spec.get("points"),
        rate=rate,
        faults=faults,
        # The emulated transmitter sits where the config says the real one does.
        placement=device.placement,
        motion_name=f"{device.name}: emulate.motion",
    )


def emulated_performers(emulators) -> dict:
    """What drives each emulated device (its motion URL and, for a performer, its
    profile), recorded in the take header as ground truth under "emulation"."""
    emulation = {}
    for name, emulator, _ in emulators:
        entry = {"motion": emulator.motion_url}
        calibration = getattr(emulator.motion, "calibration", None)
        if calibration is not None and not motion_urls.is_camera(emulator.motion):
            entry["performer"] = calibration()
        emulation[name] = entry
    return emulation


def apply_timecode_flags(studio, rate: str | None, start: str | None) -> None:
    """``--timecode-rate`` and ``--timecode-start`` over the config's ``[timecode]``: a
    start means free-run from it; a rate alone keeps the source (a free-run start is read
    again at the new rate). Errors name the flag, the value and the form expected."""
    if rate is None and start is None:
        return
    current = studio.timecode
    spelling = rate if rate is not None else current.rate
    if start is None and current.start is None:
        studio.timecode = studio_clock.TimecodeConfig(Rate.parse(spelling), current.source)
        return
    flag = "--timecode-start" if start is not None else "--timecode-rate"
    label = start if start is not None else str(current.start)
    try:
        first = Timecode.parse(label, spelling)
    except TimecodeError as error:
        where = "" if start is not None else f" (the config's free-run start {label})"
        raise ValueError(f"{flag} {start or rate}{where}: {error}") from None
    studio.timecode = studio_clock.TimecodeConfig(first.rate, studio_clock.FREE_RUN, first)


def _take_target(path: str | None) -> tuple[str | None, str | None]:
    """``(take_path, take_folder)`` of ``--out``/``--record``: an existing folder (or
    None: the current folder) names the take by slate and timecode."""
    if path is None:
        return None, "."
    if Path(path).is_dir():
        return None, path
    return path, None


def _run_bridge(
    studio,
    *,
    take_path=None,
    take_folder=None,
    slate="take",
    seconds=None,
    publish_live=True,
    emulate=False,
    emulate_motion=None,
) -> int:
    if emulate_motion is not None and not emulate:
        raise ValueError("--emulate-motion needs --emulate")
    if take_path is not None:
        folder = Path(take_path).parent
        if not folder.is_dir():
            raise takes.TakeError(
                f"{take_path}: the folder {folder} does not exist (create it, or give a take "
                "path in an existing folder)"
            )
        if os.path.lexists(take_path):
            raise takes.TakeError(f"{take_path}: already exists; a take is never overwritten")
    emulators_stop = threading.Event()
    emulators = start_emulators(studio, emulators_stop, emulate_motion) if emulate else []
    try:
        result = _stream(studio, (take_path, take_folder, slate), seconds, publish_live, emulators)
    finally:
        # The emulators' links are this program's own: they go, whatever happened.
        emulators_stop.set()
        for _, emulator, thread in emulators:
            thread.join(timeout=3)
            link = getattr(emulator, "link", None)
            if link is not None:
                link.close()
    status, silent = result
    print(f"lucy-bridge: {status['frames']} frames", file=sys.stderr)
    for device in status["devices"]:
        print(
            f"  {printable(device['name'])}: {device['records']} records, "
            f"{device['errors']} errors, {device['rejected']} refused as implausible, "
            f"{device['connects']} connects"
            + (f", {device['over_rate']} cycles over the rate" if device["over_rate"] else ""),
            file=sys.stderr,
        )
    for state in silent:
        print(
            f"lucy-bridge: {printable(state.name)} never delivered a record"
            + (f" (last error: {printable(state.last_error)})" if state.last_error else ""),
            file=sys.stderr,
        )
    # A take of a device that never delivered is all lost frames, and a take that could
    # not be written (said when it happened) is short: either fails the run.
    return 1 if silent or status["take_error"] else 0


def _report_error(event: dict) -> None:
    # Each failure is reported the moment it happens (once per distinct message), not
    # only in the summary at the end; the device keeps being retried.
    event_name = event.get("event")
    if event_name == "take-failed":
        print(
            f"lucy-bridge: {printable(event.get('error'))}; frames go on being sent",
            file=sys.stderr,
            flush=True,
        )
    elif event_name in ("error", "warning"):
        print(
            f"lucy-bridge: {printable(event.get('device'))}: {printable(event.get('error'))}"
            + (" (retrying)" if event_name == "error" else ""),
            file=sys.stderr,
            flush=True,
        )


def _stream(studio, take, seconds, publish_live, emulators):
    from .runtime import Bridge

    take_path, take_folder, slate = take
    bridge = Bridge(
        studio,
        take_path=take_path,
        take_folder=take_folder,
        slate=slate,
        seconds=seconds,
        publish_live=publish_live,
        emulation=emulated_performers(emulators),
    )
    bridge.on_event.append(_report_error)
    take_path = bridge.take_path
    stopped = threading.Event()
    _stop_on_signals(stopped.set)
    bridge.start()
    destination = f"{studio.address}:{studio.port}"
    cast = len(studio.performers)
    print(
        f"lucy-bridge: {len(studio.devices)} device(s)"
        + (f", {cast} performers" if cast > 1 else "")
        + f", frames to {destination}"
        + (f", recording {take_path}" if take_path else ""),
        file=sys.stderr,
    )
    try:
        while not stopped.is_set() and not bridge.wait(0.2):
            pass
    finally:
        bridge.stop()
    return bridge.status(), bridge.silent_devices()


def _studio(args):
    """The studio of ``--config FILE`` or of the ``--source`` URLs."""
    if args.config:
        return studio_config.load(args.config)
    return studio_config.sources(args.source)


def cmd_run(args) -> int:
    studio = _studio(args)
    apply_timecode_flags(studio, args.timecode_rate, args.timecode_start)
    take_path, take_folder = _take_target(args.record) if args.record else (None, None)
    return _run_bridge(
        studio,
        take_path=take_path,
        take_folder=take_folder,
        slate=args.slate,
        seconds=args.seconds,
        emulate=args.emulate,
        emulate_motion=args.emulate_motion,
    )


def cmd_record(args) -> int:
    studio = _studio(args)
    apply_timecode_flags(studio, args.timecode_rate, args.timecode_start)
    take_path, take_folder = _take_target(args.out)
    return _run_bridge(
        studio,
        take_path=take_path,
        take_folder=take_folder,
        slate=args.slate,
        seconds=args.seconds,
        publish_live=not args.quiet_network,
        emulate=args.emulate,
        emulate_motion=args.emulate_motion,
    )


def cmd_replay(args) -> int:
    loaded = takes.load(args.take)
    if not loaded.datagrams:
        print(f"lucy-bridge replay: {args.take} has no frames", file=sys.stderr)
        return 1
    family = socket.getaddrinfo(args.address, args.port, type=socket.SOCK_DGRAM)[0][0]
    sock = socket.socket(family, socket.SOCK_DGRAM)
    stopped = threading.Event()
    _stop_on_signals(stopped.set)
    sent = 0
    first = loaded.frames[0].capture_time_ns
    start = time.monotonic_ns()
    for frame in loaded.frames:
        if stopped.is_set():
            break
        if args.speed > 0:
            due = start + (frame.capture_time_ns - first) / args.speed
            delay = (due - time.monotonic_ns()) / 1e9
            # Waiting on the event, not sleeping: Ctrl-C and SIGTERM end a long gap at once.
            if delay > 0 and stopped.wait(delay):
                break
        # Same sequence numbers (gaps stay visible); capture time moved to now, so a
        # receiver's latency figures stay meaningful.
        frame.capture_time_ns = start + (frame.capture_time_ns - first)
        frame.sent_time_ns = time.monotonic_ns()
        try:
            sock.sendto(wire.encode(frame), (args.address, args.port))
        except OSError as error:
            sock.close()
            print(
                f"lucy-bridge replay: cannot send to {args.address}:{args.port}: "
                f"{error.strerror or error}",
                file=sys.stderr,
            )
            return 1
        sent += 1
    sock.close()
    print(f"lucy-bridge replay: {sent} frames sent", file=sys.stderr)
    return 0


def cmd_dump(args) -> int:
    loaded = takes.load(args.take)
    out = sys.stdout
    timecodes = takes.timecode_summary(loaded.frames)
    if not args.json:
        _dump_text(loaded, args.take, timecodes, out)
        return 0
    out.write(json.dumps({"header": loaded.header}) + "\n")
    for frame in loaded.frames:
        out.write(json.dumps(takes.frame_to_json(frame)) + "\n")
    summary = {**vars(loaded.report), **timecodes, "frames_per_performer": _per_performer(loaded)}
    out.write(json.dumps({"summary": summary, "events": loaded.events}) + "\n")
    return 0


def _per_performer(loaded: takes.Take) -> dict[str, int]:
    """Frames per performer id, ``{"0": 812, "1": 812}`` in id order (JSON keys are text;
    a take recorded before wire v2 is all performer 0)."""
    counts: dict[int, int] = {}
    for frame in loaded.frames:
        counts[frame.performer] = counts.get(frame.performer, 0) + 1
    return {str(performer): counts[performer] for performer in sorted(counts)}


def _cast_line(header: dict) -> str | None:
    """The header's cast as one line, ``cast: 0 anna (flock, strain), 1 ben (sim-ben;
    profile)``; None for a take without one (recorded before the cast). A header is read
    from a file: a cast of the wrong shape is said so, never a crash."""
    cast = header.get("cast")
    if cast is None:
        return None
    if not isinstance(cast, list) or not all(isinstance(entry, dict) for entry in cast):
        return "cast: (not a list of performers)"
    parts = []
    for entry in cast:
        devices = entry.get("devices")
        devices = ", ".join(map(printable, devices)) if isinstance(devices, list) else "?"
        profile = "; profile" if isinstance(entry.get("profile"), dict) else ""
        parts.append(
            f"{printable(entry.get('id'), 8)} {printable(entry.get('name'), 64)} "
            f"({devices}{profile})"
        )
    return "cast: " + ", ".join(parts)


def _utc(ns: int) -> str:
    """Nanoseconds since the Unix epoch as ISO 8601 UTC, to the nanosecond."""
    seconds, fraction = divmod(ns, 1_000_000_000)
    moment = time.gmtime(seconds) if -(2**40) < seconds < 2**40 else None
    if moment is None:  # beyond what the calendar functions take: the raw count
        return f"{ns} ns"
    return time.strftime("%Y-%m-%dT%H:%M:%S", moment) + f".{fraction:09d}Z"


def _frame_line(frame: wire.Frame) -> str:
    carried = int((frame.status != wire.STATUS_ABSENT).sum())
    parts = [
        f"#{frame.sequence}",
        f"capture {frame.capture_time_ns / 1e9:.9f} s",
        f"timecode {frame.timecode if frame.timecode is not None else '-'}",
        f"studio {_utc(frame.studio_time_ns) if frame.studio_time_ns is not None else '-'}",
        f"performer {frame.performer}",
        f"points {int(frame.valid.sum())}/{carried} valid",
    ]
    if frame.strain_status != wire.STATUS_ABSENT:
        parts.append(f"strain {len(frame.strain)}")
    if frame.camera is not None:
        parts.append("camera")
    return "  ".join(parts)


def _dump_text(loaded: takes.Take, path: str, timecodes: dict, out) -> None:
    """``dump`` without ``--json``: a line for the header, one per frame, a summary."""
    header = loaded.header
    recovered = " (header recovered from the frames)" if header.get("recovered") else ""
    versions = sorted({datagram[4] for datagram in loaded.datagrams})  # each says its own
    out.write(
        f"{path}: recorded {header.get('created_utc', 'at an unknown time')}, frames in wire "
        f"{' and '.join(f'v{v}' for v in versions) or '(none)'}{recovered}\n"
    )
    cast = _cast_line(header)
    if cast is not None:
        out.write(cast + "\n")
    for frame in loaded.frames:
        out.write(_frame_line(frame) + "\n")
    report = loaded.report
    counts = _per_performer(loaded)
    # Several performers: each one's frames; one (or a take from before the cast): none.
    performers = (
        " (" + ", ".join(f"performer {p}: {n}" for p, n in counts.items()) + ")"
        if len(counts) > 1
        else ""
    )
    captures = [frame.capture_time_ns for frame in loaded.frames]
    span = (max(captures) - min(captures)) / 1e9 if captures else 0.0
    if timecodes["timecode_rate"] is None:
        timecode = "no timecode"
    else:
        timecode = (
            f"timecode {timecodes['timecode_start']} - {timecodes['timecode_end']} "
            f"at {timecodes['timecode_rate']}"
        )
    damage = [
        f"{count} {what}"
        for count, what in (
            (report.corrupt_records, "corrupt records skipped"),
            (report.bad_frames, "undecodable frames"),
            (report.truncated_bytes, "bytes of a torn last record"),
        )
        if count
    ] + ([report.header_damage] if report.header_damage else [])
    out.write(
        f"{report.frames} frames{performers}, {span:.3f} s, {timecode}, {report.events} events"
        + (f"; {'; '.join(damage)}" if damage else "")
        + "\n"
    )


def cmd_profile(args) -> int:
    performer = motion_urls.open_motion(args.url)
    if motion_urls.is_camera(performer):
        raise ValueError(
            f"{args.url}: a profile comes from a virtual performer "
            "(sim://MOTION?height=H or bvh://FILE), not from the camera operator"
        )
    calibration = performer.calibration()
    out = args.out
    expected = "expected a .json file in a folder this user can write"
    if out.is_dir():
        raise ValueError(f"--out {out}: is a folder; {expected} (such as {out / 'profile.json'})")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(calibration, indent=2, sort_keys=True) + "\n")
    except OSError as error:
        raise ValueError(
            f"--out {out}: cannot write the profile: {error.strerror or error}; {expected}"
        ) from None
    print(f"lucy-bridge profile: {args.out} ({calibration.get('name', args.url)})")
    return 0


def cmd_monitor(args) -> int:
    from .monitor import Monitor

    monitor = Monitor(args.address, args.port)
    stopped = threading.Event()
    _stop_on_signals(stopped.set)
    deadline = None if args.seconds is None else time.monotonic() + args.seconds
    try:
        while not stopped.is_set() and (deadline is None or time.monotonic() < deadline):
            monitor.poll(args.interval)
            print(monitor.report_line(), flush=True)
    finally:
        monitor.close()
    return 0


def _points(text: str) -> list[int]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    for name in names:
        if name not in BODY_POINTS:
            raise ValueError(
                f"--points: {name!r} is not a body point; expected a comma list "
                f"of {', '.join(BODY_POINTS)}"
            )
    return [BODY_POINTS.index(n) for n in names]


def make_emulator(
    device: str,
    *,
    link=None,
    to=None,
    motion_url: str,
    points=None,
    rate=None,
    transmitter=None,
    faults: Faults | None = None,
    bones: bool = False,
    placement: Placement | None = None,
    motion_name: str = "--motion",
):
    """An emulator as ``lucy-bridge emulate`` builds it (also used by ``run --emulate``,
    whose errors name the config's key as ``motion_name``)."""
    over_udp = to is not None
    spec = registry.emulator_spec(device, over_udp=over_udp)
    if spec is None:
        if over_udp:
            raise ValueError(f"--to: {device} is a serial device; give --link PATH instead")
        raise ValueError(f"{device} sends UDP: give --to HOST:PORT")
    motion = motion_urls.open_motion(motion_url)
    _check_motion_kind(spec.emulator, device, motion, f"{motion_name} {motion_url}")
    point_list = _points(points if points is not None else spec.emulator_points)
    faults = faults or Faults()
    options = spec.emulator.cli_options(point_list, bones)
    if over_udp:
        return spec.emulator(_udp_target(to), motion, faults=faults, rate_hz=rate, **options)
    if link is None:
        raise ValueError(f"{device}: give --link PATH (where to link the pty)")
    placement = _transmitter_placement(transmitter, placement or Placement())
    emulator_rate(rate, 0.0)  # a bad rate is refused before a link is made
    try:
        Path(link).parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise LinkError(
            f"{link}: cannot make the link: {error.strerror or error} (expected a path in a "
            "folder this user can write, such as /tmp/lucy/fastrak)"
        ) from None
    pty_link = PtyLink(link)
    if pty_link.replaced_stale:
        print(
            f"lucy-bridge: {link} was a stale link to {pty_link.replaced_stale}, which no "
            "longer exists (an emulator that did not exit cleanly); replaced it",
            file=sys.stderr,
        )
    try:
        return spec.emulator(
            pty_link,
            motion,
            point_list,
            faults=faults,
            placement=placement,
            rate_hz=rate,
            **options,
        )
    except BaseException:
        pty_link.close()  # refused (say, five points on a FASTRAK): the link goes again
        raise


def _check_motion_kind(emulator, device: str, motion, named: str) -> None:
    """A camera head follows the camera operator, every other device a performer: the
    wrong one is refused up front, not a traceback at its first record."""
    camera = motion_urls.is_camera(motion)
    if emulator.camera and not camera:
        raise ValueError(f"{named}: {device} is a camera head; expected sim://camera?seed=N")
    if camera and not emulator.camera:
        raise ValueError(
            f"{named}: {device} carries a performer's sensors; expected a performer "
            "(sim://MOTION?height=H&seed=N&speed=X or bvh://FILE?scale=S&speed=X)"
        )


def _udp_target(to: str) -> tuple[str, int]:
    """``--to HOST:PORT`` as ``(host, port)``: the port 1..65535, the host resolving."""
    form = "--to HOST:PORT such as 127.0.0.1:40000"
    host, port = urls.host_port(to, form)
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError):
        raise ValueError(
            f"--to {to}: {host!r} does not resolve; expected an IP address or a host name ({form})"
        ) from None
    return host, port


def _transmitter_placement(transmitter: str | None, placement: Placement) -> Placement:
    """``--transmitter X,Y,Z[,W,QX,QY,QZ]`` (metres, quaternion), else ``placement``."""
    if not transmitter:
        return placement
    try:
        values = parse_triple(transmitter)
    except ValueError:
        values = ()
    if len(values) not in (3, 7):
        raise ValueError(f"--transmitter {transmitter!r}: expected X,Y,Z or X,Y,Z,W,QX,QY,QZ")
    return Placement(values[:3], values[3:] if len(values) == 7 else Placement().orientation)


def cmd_emulate(args) -> int:
    faults = Faults(
        noise=args.noise,
        drop=args.drop,
        truncate=args.truncate,
        flip=args.flip,
        vanish_s=args.vanish,
        vanish_at_s=args.vanish_at,
        vanish_every_s=args.vanish_every,
        seed=args.seed,
    )
    emulator = make_emulator(
        args.device,
        link=args.link,
        to=args.to,
        motion_url=args.motion,
        points=args.points,
        rate=args.rate,
        transmitter=args.transmitter,
        faults=faults,
        bones=args.bones,
    )
    stop = threading.Event()
    _stop_on_signals(stop.set)
    where = args.to or args.link
    print(
        f"lucy-bridge emulate: {args.device} at {where}, driven by {args.motion}",
        file=sys.stderr,
        flush=True,
    )
    try:
        emulator.run(stop, duration_s=args.seconds)
    finally:
        link = getattr(emulator, "link", None)
        if link is not None:
            link.close()
    print(f"lucy-bridge emulate: faults injected {faults.injected}", file=sys.stderr)
    return 0
