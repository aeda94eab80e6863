"""Plain functions behind the ``lucy`` command and the operators (they import bpy).

Each takes explicit options and a ``report`` callback (``report(level, message)`` with
level ``"INFO"``, ``"WARNING"`` or ``"ERROR"``), so operators stay thin.
"""

from __future__ import annotations

import json
import math
import socket
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import bpy

from ..common import urls
from ..common.body import BODY_POINTS
from ..rigs.build_lucy import build_lucy_rig
from .blender.render_setup import RenderOptions, setup_render
from .blender.report import Report
from .blender.report import print_report as _print_report
from .core.methods import DriveTarget, RetargetMethod


def save_blend(out: Path) -> None:
    """Save the open file as ``out`` (uncompressed), by Blender's public operator.

    ``bpy.ops`` evaluates the active view layer around every operator (the Python wrapper
    in 4.5 and 5.0, the C callable in 5.3). After a bake that evaluation makes the
    depsgraph's copy-on-evaluation duplicate of the new action, every key a second time:
    about 1.5 GiB more at the peak for an hour's take (``docs/bench-bake.md``). No public
    way saves without it on 4.5, 5.0 or 5.3: ``bpy.data.libraries.write`` copies every
    datablock into its partial-write context (the same second copy), and drops the
    interface and the file's active scene. The old way round, the operator called through
    Blender's private ``_bpy.ops.call``, is gone in 5.3. ``lucy bake``'s check evaluates
    the scene anyway (``addon/blender/bake_check.py``), so only ``--no-check`` pays it.
    """
    bpy.ops.wm.save_as_mainfile(filepath=str(out), compress=False)


def build_rig_file(out: Path, report: Report = _print_report) -> Path:
    """Build Lucy into a new empty file, set up the render, and save it as ``out``."""
    out = Path(out).resolve()
    if out.suffix != ".blend":
        raise ValueError(f"{out}: the rig is saved as a .blend file (expected FILE.blend)")
    out.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.name = "Lucy"
    arm = build_lucy_rig(scene)
    setup_render(scene, RenderOptions())
    save_blend(out)
    report("INFO", f"Lucy built: {len(arm.data.bones)} bones, saved to {out}")
    return out


def bake_file(
    take: Path,
    out: Path,
    rig: Path | None = None,
    method: RetargetMethod | str = RetargetMethod.TABLES,
    target: DriveTarget | str = DriveTarget.AUTO,
    fps: float | None = None,
    tables: Path | None = None,
    profile: Path | None = None,
    nla_strip: bool = False,
    bone_map: Path | None = None,
    report: Report = _print_report,
    start_frame: int | None = None,
    performer: int | None = None,
    binds: Sequence[tuple[int, str]] = (),
    armature: str | None = None,
    check: bool = True,
) -> list:
    """Bake ``take`` onto Lucy (built anew, or the rig in ``rig``) and save ``out``.
    Returns the :class:`~.blender.bake.BakeResult` of each rig baked.

    ``fps`` None: the take's timecode rate (else the scene's); ``start_frame`` None: the
    keys at the take's timecode frames when the rates agree, else from frame 1.

    ``performer``: the performer (an id of the take's cast, default 0) baked onto the rig
    (``armature``, the armature object of that name in ``rig``'s scene; None: its only
    armature (several are refused, listed: :func:`pick_armature`), or Lucy). ``binds``:
    (performer id, armature object name) pairs instead, several rigs from one take: each
    named armature of ``rig`` gets its own performer's action (the studio camera is keyed
    once, with the first pair); a ``profile`` or ``bone_map`` then serves one pair only.

    ``target`` AUTO: the rig's own IK controls where it has them, else FK. A rig that was
    in Edit Mode is switched to Object Mode first, and saved so. Each bake's rig, bone map
    (its kind and where it came from), resolved target and keyed controls are reported
    (:func:`describe_bake`).

    ``check`` (default on): after each bake the mapped bones are evaluated at a few frames
    and must be where the take puts them (:mod:`.blender.bake_check`); a bake they do not
    follow (constraints override the keys) raises :class:`~.blender.bake_check.BakeCheckError`
    naming the bone, the distance, the frame, why and what to do, and ``out`` is not
    written.

    ``bone_map``: a bone-map preset (JSON), or the ``.vrm``/``.glb``/``.gltf`` the rig was
    imported from (its VRM humanoid), for the rig; without one the rig's stored map is
    used, or the roles are detected from its bone names and hierarchy."""
    from .blender.bake import BakeOptions
    from .core.profile import PerformerProfile
    from .core.tables import CorrespondenceTables
    from .core.vrm_humanoid import load_bone_map as load_vrm_or_preset

    out = Path(out).resolve()
    if out.suffix != ".blend":
        raise ValueError(f"{out}: the bake is saved as a .blend file (expected OUT.blend)")
    take = Path(take)
    if not take.is_file():
        raise FileNotFoundError(f"{take}: no such take file")
    _check_binds(binds, rig, performer, profile, bone_map)
    if armature is not None and binds:
        raise ValueError("--armature is for one rig; with --bind each pair names its armature")
    if armature is not None and rig is None:
        raise ValueError(f"--armature {armature!r} needs --rig FILE.blend, the file holding it")
    options = BakeOptions(
        method=method,
        target=target,
        fps=fps,
        nla_strip=nla_strip,
        start_frame=start_frame,
        tables=CorrespondenceTables.load(tables) if tables else None,
        profile=PerformerProfile.load(profile) if profile else None,
        bone_map=load_vrm_or_preset(bone_map) if bone_map else None,
        performer=performer or 0,
    )
    options.check()
    if binds:  # every performer asked for is checked before the first bake
        from .take_io import read_cast

        cast = read_cast(take)
        for who, _ in binds:
            cast.member(int(who), take)
    scene, rigs = _open_rigs(rig, binds, armature)
    leave_edit_mode(scene, report)
    if binds:
        options = [
            replace(options, performer=int(who), camera=k == 0) for k, (who, _) in enumerate(binds)
        ]
    else:
        options = [options]

    def progress(fraction: float, message: str) -> None:
        report("INFO", f"{fraction * 100:3.0f}% {message}")

    results = [
        bake_checked(take, arm, scene, each, report, progress, check=check, bone_map_file=bone_map)
        for arm, each in zip(rigs, options, strict=True)
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    save_blend(out)
    for result in results:
        timings = ", ".join(f"{k} {v:.2f} s" for k, v in result.timings_s.items())
        action = result.action or result.camera_action  # a camera take keys no rig
        report("INFO", f"{action.name!r}: {timings}")
    report("INFO", f"saved {out}")
    return results


def bake_checked(
    take: Path,
    arm_obj,
    scene,
    options,
    report: Report = _print_report,
    progress=None,
    check: bool = True,
    bone_map_file: Path | None = None,
):
    """One bake of ``take`` onto ``arm_obj`` (:func:`.blender.bake.bake_take`), what it
    did reported (:func:`describe_bake`) and, with ``check``, checked
    (:mod:`.blender.bake_check`). Returns the ``BakeResult``.

    A failed check raises :class:`~.blender.bake_check.BakeCheckError` after taking the
    bake back off the rig (:func:`.blender.bake_check.take_back`: the body action removed,
    the rig's own action, the scene's frame range and rate as they were; the studio
    camera's keys, made from its own data, stay): a rig that does not move is not left
    looking baked."""
    from .blender.bake import bake_take
    from .blender.bake_check import BakeCheckError, bake_state, check_bake, take_back

    before = bake_state(scene, arm_obj)
    kwargs = {"progress": progress} if progress is not None else {}
    result = bake_take(take, arm_obj, scene, options, report=report, **kwargs)
    if result.action is None:  # a camera take: no rig keyed, nothing to check
        return result
    for line in describe_bake(arm_obj, options, result, bone_map_file):
        report("INFO", line)
    if not check:
        return result
    verdict = check_bake(take, arm_obj, scene, options, result)
    report("INFO", verdict.describe())
    try:
        verdict.raise_if_failed()
    except BakeCheckError:
        take_back(scene, arm_obj, result, before)
        raise
    return result


def pick_armature(scene, name: str | None, where, option: str = "--armature"):
    """The armature object to drive in ``scene`` (``where``: the file it came from, for
    the message): the one named ``name``; ``name`` None: the scene's only armature.

    Several armatures and no name is refused, listing them, rather than guessed: a
    generated Rigify rig sits beside its metarig, a character beside a prop rig or a
    second character, and the first in the file's order is as often the wrong one as the
    right; a bake onto the wrong one would look successful. Raises ``ValueError``."""
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    listed = ", ".join(repr(o.name) for o in armatures)
    if not armatures:
        raise ValueError(f"{where}: no armature in the scene to drive")
    if name is not None:
        for obj in armatures:
            if obj.name == name:
                return obj
        raise ValueError(f"{where}: no armature named {name!r} ({option}); it has {listed}")
    if len(armatures) > 1:
        raise ValueError(
            f"{where}: the scene has {len(armatures)} armatures ({listed}): name the one to "
            f"drive with {option} NAME"
        )
    return armatures[0]


def leave_edit_mode(scene, report: Report = _print_report) -> None:
    """Every object of ``scene`` in Edit Mode to Object Mode (an armature's edits reach
    its bones only so, and a rig saved in Edit Mode shows no action), said once each."""
    for obj in scene.objects:
        if obj.mode != "EDIT":
            continue
        with bpy.context.temp_override(active_object=obj, object=obj, selected_objects=[obj]):
            bpy.ops.object.mode_set(mode="OBJECT")
        report("INFO", f"{obj.name}: was in Edit Mode; switched to Object Mode for the bake")


def describe_bake(arm_obj, options, result, bone_map_file: Path | None = None) -> list[str]:
    """What a bake did, in lines for the report: the rig (the armature object) and its
    kind, where its bone map came from (``bone_map_file``, stored on the armature, or
    detected), the target asked and resolved, and the controls keyed (count and the first
    names)."""
    from .blender.bake_check import keyed_bones
    from .blender.character import bone_map_for, stored_bone_map

    if options.bone_map is not None:
        where = f"from {bone_map_file}" if bone_map_file is not None else "given"
    elif stored_bone_map(arm_obj) is not None:
        where = "stored on the armature"
    else:
        where = "detected from its bone names and hierarchy (not stored)"
    bone_map = bone_map_for(arm_obj, options.bone_map)
    baked = json.loads(result.action["lucy_bake"])
    asked = DriveTarget(options.target)
    resolved = DriveTarget(baked["target"])
    target = resolved.value if asked is resolved else f"{resolved.value} (asked {asked.value})"
    bones = keyed_bones(result.action)
    shown = ", ".join(bones[:KEYED_SHOWN]) + (
        f" and {len(bones) - KEYED_SHOWN} more" if len(bones) > KEYED_SHOWN else ""
    )
    return [
        f"rig {arm_obj.name!r}: kind {bone_map.kind}, bone map {where}, "
        f"{len(bone_map.bones)} roles",
        f"target {target}: {len(bones)} bone(s) keyed: {shown}",
    ]


KEYED_SHOWN = 12
"""At most this many keyed bones are named in a bake's report (the count is always said)."""


def _check_binds(binds, rig, performer, profile, bone_map) -> None:
    """Refuse a ``--bind`` list that cannot be baked, before Blender opens anything."""
    if not binds:
        return
    if rig is None:
        raise ValueError("--bind needs --rig FILE.blend, the file holding the armatures")
    if performer is not None:
        raise ValueError("--performer is for one rig; with --bind each pair names its performer")
    names = [name for _, name in binds]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"--bind: armature(s) {twice} bound more than once; one performer each")
    if len(binds) > 1 and (profile is not None or bone_map is not None):
        option = "--profile" if profile is not None else "--bone-map"
        raise ValueError(
            f"{option} serves one rig: with several --bind pairs each performer's profile "
            "comes from the take's cast and each rig's bone map from the rig (bake one "
            "pair at a time to give one)"
        )


def _open_rigs(
    rig: Path | None, binds, armature: str | None = None
) -> tuple[bpy.types.Scene, list[bpy.types.Object]]:
    """The scene and the armatures to bake onto: Lucy built anew (no ``rig``), the
    armature of ``rig``'s scene :func:`pick_armature` picks, or each armature ``binds``
    names in it."""
    if rig is None:
        bpy.ops.wm.read_homefile(use_empty=True)
        scene = bpy.context.scene
        arm = build_lucy_rig(scene)
        setup_render(scene, RenderOptions())
        return scene, [arm]
    rig = Path(rig).resolve()
    if not rig.is_file():
        raise FileNotFoundError(f"{rig}: no such .blend file")
    bpy.ops.wm.open_mainfile(filepath=str(rig))
    scene = bpy.context.scene
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if not armatures:
        raise ValueError(f"{rig}: no armature in the scene to bake onto")
    if not binds:
        return scene, [pick_armature(scene, armature, rig)]
    by_name = {o.name: o for o in armatures}
    missing = [name for _, name in binds if name not in by_name]
    if missing:
        raise ValueError(
            f"{rig}: no armature named {missing[0]!r} in the scene (--bind); it has "
            f"{', '.join(repr(n) for n in by_name)}"
        )
    return scene, [by_name[name] for _, name in binds]


def calibrate_file(
    take: Path,
    out: Path,
    mounting: Path | None = None,
    hold_s: float = 0.5,
    name: str | None = None,
    report: Report = _print_report,
    performer: int = 0,
):
    """Calibrate a performer of a calibration take (the steps of
    ``addon/core/calibration.py``, held in order) and save the profile as ``out`` (JSON).

    ``performer``: the id (in the take's cast, default 0) whose frames are calibrated;
    ``name`` None: the cast's name for it (a take without a cast: the take's file stem).

    ``mounting``: a performer profile JSON whose sensor position offsets (where each
    sensor sits on its segment) are used; without one the sensors are taken to sit on
    their attention points. ``hold_s``: how long each pose was held (seconds).
    Errors (:class:`ValueError`) name the step that was not found."""
    from .core.calibration import STEP_NAMES, calibrate_take
    from .core.profile import PerformerProfile
    from .take_io import load_take

    take = Path(take)
    out = Path(out)
    if out.suffix != ".json":
        raise ValueError(f"{out}: the profile is saved as JSON (expected PERFORMER.json)")
    if not take.is_file():
        raise FileNotFoundError(f"{take}: no such take file")
    check_seconds("--hold", hold_s)
    offsets = PerformerProfile.load(mounting).sensor_positions if mounting else None
    arrays = load_take(take, performer=performer)
    if arrays.unknown_performers:
        report("WARNING", arrays.describe())
    default_name = arrays.member.name if arrays.cast.declared else take.stem
    try:
        profile = calibrate_take(
            arrays,
            hold_s=hold_s,
            mounting=offsets,
            name=name or default_name,
            source=str(take),
        )
    except ValueError as error:
        raise ValueError(f"{take}: {error}") from None
    out.parent.mkdir(parents=True, exist_ok=True)
    profile.save(out)
    if offsets is None:
        report("INFO", "sensor position offsets taken as zero (no --mounting profile given)")
    report(
        "INFO",
        f"calibrated {len(STEP_NAMES)} steps: stature {profile.height:.3f} m, arm "
        f"{profile.arm_length:.3f} m, leg {profile.leg_length:.3f} m; saved {out}",
    )
    return profile


def check_seconds(option: str, value: float) -> float:
    """``value`` if it is a finite number of seconds > 0, else a ``ValueError`` naming
    ``option`` (nan, inf, 0 or less would run for no time or for ever, saying nothing)."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{option} {value}: expected a finite number of seconds > 0")
    return value


def parse_frames(text: str) -> range:
    """``"A:B"`` or ``"A:B:STEP"`` (inclusive of B) or ``"A"`` to the frames to render."""
    try:
        parts = [int(p) for p in text.split(":")]
    except ValueError:
        raise ValueError(f"--frames {text!r}: expected A:B or A:B:STEP, e.g. 1:30") from None
    if not 1 <= len(parts) <= 3:
        raise ValueError(f"--frames {text!r}: expected A:B or A:B:STEP, e.g. 1:30")
    first, last, step = parts[0], parts[1] if len(parts) > 1 else parts[0], 1
    if len(parts) == 3:
        step = parts[2]
    if last < first:
        raise ValueError(f"--frames {text!r}: the last frame comes before the first")
    if step < 1:
        raise ValueError(f"--frames {text!r}: the step must be 1 or more")
    return range(first, last + 1, step)


def parse_resolution(text: str) -> tuple[int, int]:
    """``"WxH"`` to (width, height) in pixels."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--resolution {text!r}: expected WxH, e.g. 1920x1080") from None
    if not (4 <= w <= 16384 and 4 <= h <= 16384):
        raise ValueError(f"--resolution {text!r}: width and height must be 4 to 16384 pixels")
    return w, h


def render_file(
    blend: Path,
    out_dir: Path | None,
    frames: range | None = None,
    resolution: tuple[int, int] = (1920, 1080),
    transparent: bool = False,
    report: Report = _print_report,
    video: Path | None = None,
    samples: int = RenderOptions.samples,
) -> list[Path]:
    """Open ``blend``, set up the keying render and write ``lucy_####.png`` per frame to
    ``out_dir``, and/or the same frames as one MP4 (H.264) to ``video`` through Blender's
    own FFMPEG output, played at the scene's rate over the frame step (real time)."""
    blend = Path(blend).resolve()
    if not blend.is_file():
        raise FileNotFoundError(f"{blend}: no such .blend file")
    if out_dir is None and video is None:
        raise ValueError("nothing to write: give --out DIR, --video FILE.mp4 or both")
    if video is not None and Path(video).suffix.lower() != ".mp4":
        raise ValueError(f"--video {video}: expected a FILE.mp4")
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    scene = bpy.context.scene
    options = RenderOptions(resolution=resolution, transparent=transparent, samples=samples)
    setup_render(scene, options)
    frames = frames or range(scene.frame_start, scene.frame_end + 1)
    written = []
    if out_dir is not None:
        out_dir = Path(out_dir).resolve()
        out_dir.mkdir(parents=True, exist_ok=True)
        for count, frame in enumerate(frames, start=1):
            scene.frame_set(frame)
            path = out_dir / f"lucy_{frame:04d}.png"
            scene.render.filepath = str(path)
            bpy.ops.render.render(write_still=True)
            written.append(path)
            report("INFO", f"frame {frame} ({count}/{len(frames)}) -> {path}")
    if video is not None:
        written.append(_render_video(scene, frames, Path(video).resolve()))
        report("INFO", f"{len(frames)} frames -> {written[-1]}")
    return written


def _render_video(scene, frames: range, path: Path) -> Path:
    """Render ``frames`` into one MP4 with Blender's FFMPEG output (4.4 to 5.0)."""
    if not bpy.app.build_options.codec_ffmpeg:
        raise RuntimeError("this Blender is built without FFmpeg: no video output")
    path.parent.mkdir(parents=True, exist_ok=True)
    render = scene.render
    image = render.image_settings
    if hasattr(image, "media_type"):  # Blender 5.0: video is its own media type
        image.media_type = "VIDEO"
    image.file_format = "FFMPEG"
    image.color_mode = "RGB"  # H.264 has no alpha: a transparent film shows black
    ffmpeg = render.ffmpeg
    ffmpeg.format = "MPEG4"
    ffmpeg.codec = "H264"
    ffmpeg.constant_rate_factor = "MEDIUM"
    ffmpeg.audio_codec = "NONE"
    render.fps_base = float(frames.step)  # every STEP-th frame, still in real time
    render.use_file_extension = False
    render.filepath = str(path)
    scene.frame_start, scene.frame_end, scene.frame_step = frames.start, frames[-1], frames.step
    bpy.ops.render.render(animation=True)
    if not path.is_file():
        raise RuntimeError(f"Blender wrote no video at {path}")
    return path


def live_file(
    source: str,
    profile: Path | None = None,
    rig: Path | None = None,
    seconds: float = 10.0,
    record: Path | None = None,
    method: RetargetMethod | str = RetargetMethod.TABLES,
    target: DriveTarget | str = DriveTarget.AUTO,
    report: Report = _print_report,
    summary_json: Path | None = None,
    pose_log: Path | None = None,
    control: str | None = None,
    armature: str | None = None,
) -> dict:
    """Run a live session headless: receive ``source`` (``udp://HOST:PORT``; a multicast
    group joins it) for ``seconds``, ticking once per studio frame when the stream carries
    timecode (else at the scene's frame rate; timers never run in headless bpy), and
    optionally record the take. A tick that falls behind does not burst to catch up: the
    next tick takes the newest frame anyway. (The picture is a render node's job:
    ``lucy render-node``, :mod:`.render_node_command`; the operator's session never
    renders.)
    ``pose_log``: an ``.npz`` of every locked frame shown (``frames`` frame counts on
    the studio grid, ``performers``, ``late`` (the newest frame stood in for a body frame
    that never came), ``bone_heads`` (K, B, 3) m armature space), so that
    two machines' poses can be compared frame by frame; created empty once the session
    listens.
    ``control``: ``udp://HOST_OR_GROUP:PORT`` to publish the session's state to render
    nodes on (:mod:`.program.control`; the summary's ``"control"`` says what was sent).
    ``armature``: the armature object of ``rig``'s scene to drive (None: its only one;
    several are refused, listed); ``target`` AUTO: its own IK controls where it has them,
    else FK.
    Returns the link statistics and tick counts as a dict (the summary), also written
    to ``summary_json`` when given."""
    from .blender.live_session import LiveSession
    from .core.profile import PerformerProfile
    from .live import LiveReceiverError

    check_seconds("--seconds", seconds)
    # The one URL parser of both programs; an empty host stays empty (every interface).
    listen = urls.udp_listen(
        source, "udp://HOST:PORT (the bridge's frames, e.g. udp://127.0.0.1:47474)"
    )
    publisher = _control_publisher(control) if control is not None else None
    profile_data = PerformerProfile.load(profile) if profile is not None else None
    if rig is None and armature is not None:
        raise ValueError(f"--armature {armature!r} needs --rig FILE.blend, the file holding it")
    if rig is not None:
        if not Path(rig).is_file():  # Blender's own error would be two lines
            raise FileNotFoundError(f"--rig {rig}: no such .blend file")
        bpy.ops.wm.open_mainfile(filepath=str(Path(rig).resolve()))
    else:
        bpy.ops.wm.read_homefile(use_empty=True)
        build_lucy_rig(bpy.context.scene)
        setup_render(bpy.context.scene, RenderOptions())
    scene = bpy.context.scene
    arm = pick_armature(scene, armature, f"--rig {rig}")
    leave_edit_mode(scene, report)  # a pose written into a rig in Edit Mode never shows
    session = LiveSession(
        arm.name,
        profile_data,
        port=listen.port,
        address=listen.host,
        multicast_group=listen.group,
        method=method,
        target=target,
    )
    try:
        session.start()
    except LiveReceiverError as error:  # a busy port, an unknown host, another machine's
        raise LiveReceiverError(f"--source {source}: {error}") from None
    session.control = publisher
    poses = PoseLog(pose_log, session) if pose_log is not None else None
    seconds_stats = []  # one LinkStats a second: latency over the whole run, not the last
    shown_per_s = []  # capture -> shown (median, p95 ms) a second, beside seconds_stats
    try:
        if record is not None:
            # From before the first datagram: a take needs no profile (a calibration take
            # is recorded without one) and no pose shown.
            session.start_recording(record)
        _live_loop(session, scene, seconds, (seconds_stats, shown_per_s), report)
    finally:
        summary = session.receiver.stop_recording() if session.receiver.recording else None
        stats = session.receiver.stats()
        truth = session.truth_summary()  # the on-air state as the session ended, not "stopped"
        driven = _driven(session)
        session.stop()
        if poses is not None:
            poses.write()
    result = _live_summary(session, stats, seconds_stats, scene, seconds)
    # What the Live panel says (addon/live/on_air.py): on_air, on_air_line, devices,
    # capture_to_shown_ms over the last second, and per second over the run.
    result.update(truth, capture_to_shown_ms_per_s=shown_per_s, **driven)
    result["recorded"] = str(record) if summary is not None else None
    result["recording_error"] = summary.failure if summary is not None else ""
    result["last_error"] = result["last_error"] or result["recording_error"]
    if publisher is not None:
        result["control"] = _control_summary(publisher, control, session)
    if summary_json is not None:
        Path(summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(summary_json).write_text(json.dumps(result, indent=1))
    brief = {k: v for k, v in result.items() if not isinstance(v, list | dict)}
    report("INFO", "live: " + ", ".join(f"{k} {v}" for k, v in brief.items()))
    if not result["applied"] and session.status.message:
        report("WARNING", f"live: no pose applied: {session.status.message}")
    if summary is not None and summary.failure:
        raise RecordingError(
            f"--record {record}: {summary.failure}; {summary.errors} frames not written"
        )
    return result


def _driven(session) -> dict:
    """``lucy live``'s rig, the target asked and the one it resolved to (None: the rig was
    never prepared, no frame came)."""
    character = session.primary
    prepared = character.prepared
    return {
        "rig": character.rig_name,
        "target_asked": DriveTarget(session.target).value,
        "target": prepared.target.value if prepared is not None else None,
    }


class RecordingError(OSError):
    """``lucy live --record``: the take could not be written to the end (a full disk);
    the live session ran its time and the take holds the frames written before."""


def _live_loop(session, scene, seconds: float, per_second: tuple[list, list], report: Report):
    """``lucy live``'s ticks for ``seconds`` (or until Ctrl-C or SIGTERM): locked, to each
    studio frame's target moment; free, at the scene's rate. A recording that stops
    writing is reported at once (the session goes on). ``per_second``: the lists that
    gather the receiver's stats and capture -> shown (median, p95 ms) once a second."""
    import time

    from .blender.render_node import StopOnSignal

    interval = scene.render.fps_base / scene.render.fps
    seconds_stats, shown_per_s = per_second
    told = False
    with StopOnSignal() as stop:
        start = time.monotonic()
        next_tick = start
        next_stats = start + 1.0
        while time.monotonic() - start < seconds and not stop:
            if time.monotonic() >= next_stats:
                seconds_stats.append(session.receiver.stats())
                shown_per_s.append(session.capture_to_shown()[:2])
                next_stats += 1.0
            session.tick(scene)
            if not told and session.receiver.recording_failure:
                told = True
                report("ERROR", f"recording {session.receiver.recording_failure}")
            if session.status.locked:  # to the next studio frame's target moment
                time.sleep(session.seconds_to_next_tick(scene))
            else:
                next_tick = max(next_tick + interval, time.monotonic())
                time.sleep(max(0.0, next_tick - time.monotonic()))


# --------------------------------------------------------------------------------------
# Bone maps and landmarks (behind the Lucy tab's Bone Map panel)


def detect_bone_map(arm_obj: bpy.types.Object, report: Report = _print_report):
    """Detect ``arm_obj``'s bone map from names and hierarchy and keep it on the armature
    (replacing an edited one). Returns the :class:`..core.bone_map.Detection`."""
    from .blender.character import detect_armature_bone_map, store_bone_map

    detection = detect_armature_bone_map(arm_obj)
    store_bone_map(arm_obj, detection.bone_map)
    report("WARNING" if detection.missing_required else "INFO", detection.describe())
    return detection


def save_bone_map(arm_obj: bpy.types.Object, path: Path, report: Report = _print_report) -> Path:
    """Save the armature's bone map (stored, else detected) as a JSON preset."""
    from .blender.character import bone_map_for

    path = Path(path)
    if path.suffix.lower() != ".json":
        raise ValueError(f"{path}: a bone-map preset is a .json file")
    bone_map = bone_map_for(arm_obj)
    path.parent.mkdir(parents=True, exist_ok=True)
    bone_map.save(path)
    report("INFO", f"bone map ({len(bone_map.bones)} roles) saved to {path}")
    return path


def load_bone_map(arm_obj: bpy.types.Object, path: Path, report: Report = _print_report):
    """Load a JSON preset and keep it on the armature; raises ``ValueError`` naming the
    field, or the roles whose bones this armature does not have."""
    from .blender.character import store_bone_map
    from .core.vrm_humanoid import load_bone_map as load_vrm_or_preset

    bone_map = load_vrm_or_preset(path)
    missing = bone_map.missing_bones([b.name for b in arm_obj.data.bones])
    if missing:
        shown = ", ".join(f"{role} -> {bone!r}" for role, bone in list(missing.items())[:4])
        raise ValueError(
            f"{path}: armature {arm_obj.name!r} has no bone for {len(missing)} role(s) of the "
            f"preset ({shown})"
        )
    store_bone_map(arm_obj, bone_map)
    report("INFO", f"bone map {bone_map.kind!r} ({len(bone_map.bones)} roles) loaded from {path}")
    return bone_map


def place_landmarks(
    arm_obj: bpy.types.Object, replace: bool = False, report: Report = _print_report
) -> list:
    """Create the ``LM-*`` landmark empties the armature lacks (all with ``replace``)."""
    from .blender.character import create_landmark_empties

    made = create_landmark_empties(arm_obj, replace=replace)
    report("INFO", f"{len(made)} landmarks placed on {arm_obj.name!r}")
    return made


def _live_summary(session, stats, seconds_stats, scene, seconds: float) -> dict:
    """``lucy live``'s summary: tick counts, the link's statistics (and per second over
    the run), point health, the studio clock (:func:`studio_clock_summary`)."""
    return {
        "ticks": session.status.ticks,
        "applied": session.status.applied,
        "received": stats.received,
        "lost": stats.lost,
        "late": stats.late,
        "malformed": stats.malformed,
        "transit_median_ms": stats.transit_median_ms,
        "last_error": session.status.last_error,
        "in_order": stats.in_order,
        "repeated": stats.repeated,
        "too_old": stats.too_old,
        "restarts": stats.restarts,
        "recorded_frames": stats.recorded_frames,
        "seconds": seconds,
        "resolution": [scene.render.resolution_x, scene.render.resolution_y],
        "point_status": dict(zip(BODY_POINTS, stats.point_status, strict=True)),
        "camera_status": stats.camera_status,
        # Per-second medians and 95th percentiles (ms) over the run, None where no frame.
        "transit_ms_per_s": [(s.transit_median_ms, s.transit_p95_ms) for s in seconds_stats],
        "build_ms_per_s": [(s.build_median_ms, s.build_p95_ms) for s in seconds_stats],
        "frames_per_s": [s.frames_per_s for s in seconds_stats],
        **studio_clock_summary(session, stats),
    }


def _control_summary(publisher, destination: str, session) -> dict:
    """``lucy live --control``'s part of the summary: what the publisher sent."""
    sent = publisher.stats()
    return {
        "destination": destination,
        "revision": sent.revision,
        "sent": sent.sent,
        "send_errors": sent.send_errors,
        "datagram_bytes": sent.datagram_bytes,
        "compressed": sent.compressed,
        "status": session.status.control,
    }


def _control_publisher(control: str):
    """The ``--control udp://HOST_OR_GROUP:PORT`` publisher (``UrlError``/``ControlError``
    name the text)."""
    from .program.control import ControlPublisher

    form = (
        "udp://HOST_OR_GROUP:PORT (render nodes' control channel, e.g. udp://239.255.76.67:47476)"
    )
    url = urls.parse(control, form)
    if url.scheme != "udp":
        raise urls.UrlError(f"{control}: scheme {url.scheme!r} is not udp (expected {form})")
    url.check_known(set(), form)
    host, port = url.host_port(form, default_host=None)
    try:  # an unknown host would fail every send, counted and never said
        socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as error:
        raise urls.UrlError(
            f"--control {control}: host {host!r} does not resolve ({error}); expected {form}"
        ) from None
    return ControlPublisher(host, port)


class PoseLog:
    """Every locked frame a live session shows: frame count, performer id and the pose's
    bone heads (m, armature space), written as ``.npz`` by :meth:`write`. The file is
    created (empty) at once, so a caller can tell the session is listening."""

    def __init__(self, path: Path, session) -> None:
        self.path = Path(path)
        self.frames: list[int] = []
        self.performers: list[int] = []
        self.late: list[bool] = []
        self.heads: list = []
        session.on_pose = self.note
        self.write()

    def note(self, frame: int, performer: int, pose, late: bool = False) -> None:
        self.frames.append(frame)
        self.performers.append(performer)
        self.late.append(late)
        self.heads.append(pose.bone_heads()[0])

    def write(self) -> None:
        import numpy as np

        self.path.parent.mkdir(parents=True, exist_ok=True)
        heads = np.array(self.heads, dtype=float) if self.heads else np.zeros((0, 0, 3))
        partial = self.path.with_name(self.path.name + ".partial.npz")
        np.savez(
            partial,
            frames=np.array(self.frames, dtype=np.int64),
            performers=np.array(self.performers, dtype=np.int64),
            late=np.array(self.late, dtype=bool),
            bone_heads=heads,
        )
        partial.replace(self.path)


def studio_clock_summary(session, stats) -> dict:
    """The studio clock's part of ``lucy live``'s summary: locked or free, the last
    timecode and rate, frames shown, repeated and skipped against the frame clock, phase
    jitter, this machine's clock against the bridge's (with its warning), and frames per
    performer id (unknown ones named)."""
    status = session.status
    lock = session.frame_lock_stats()
    return {
        "locked": status.locked,
        "timecode": status.timecode,
        "timecode_rate": status.rate,
        "frames_shown": lock.shown,
        "frames_repeated": lock.repeated,
        "frames_skipped": lock.skipped,
        "frames_late": status.late,
        "lock_restarts": lock.restarts,
        "phase_median_frames": lock.phase_median_frames,
        "phase_p99_frames": lock.phase_p99_frames,
        "clock_offset_ms": stats.studio_clock_offset_ms,
        "clock_warning": status.clock_warning,
        "performer_frames": {str(p): n for p, n in stats.performer_frames},
        "unknown_performers": {str(p): n for p, n in status.unknown_performers.items()},
    }
