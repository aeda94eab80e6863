"""The program video: a render node's RGBA frames as one QuickTime (.mov) with alpha,
encoded by Blender's own FFMPEG output in a scratch scene of its own.

How. :func:`write_program_video` makes a new scene, puts the frame files on its sequencer
as image strips (one strip per run of up to :data:`FRAMES_PER_STRIP` frames in one
folder; a frame the node skipped is the
previous frame's file again, so the video runs at the studio rate with no gap), sets the
scene's output to FFMPEG / QuickTime at the studio rate (``fps / fps_base`` exact), renders
the animation and removes the scene. The caller's scene and its render settings are never
touched. The colour pipeline is the identity on 8-bit frames: the Standard view transform,
no look, exposure 0, gamma 1, no dither, and straight alpha in and out.

Which codec (measured with Blender 4.5.18 LTS and 5.0.1, the same answers on both).
Blender's RNA offers RGBA in a QuickTime for these codecs (``image_settings.color_mode``
accepts ``RGBA`` once ``ffmpeg.codec`` is set; :func:`alpha_video_codecs` asks it):

- QTRLE (QuickTime Animation): alpha exact (lossless); 19 ms (5.0) / 29 ms (4.5) a
  960x540 frame; 318 KiB a frame.
- PNG (PNG in MOV): alpha exact (lossless); 32 / 76 ms; 137 KiB.
- FFV1: alpha exact (lossless); 49 / 75 ms; 64 KiB.
- HUFFYUV: alpha exact (lossless); 21 / 32 ms; 541 KiB.
- PRORES with profile 4444 or 4444 XQ: lossy, and straight alpha is not kept: a pixel
  (200, 100, 50, 64) came back (255, 255, 198, 64); 53 / 78 ms; 118 KiB.
- WEBM (VP9): RNA offers RGBA, but Blender cannot open a .mov with it ("Could not
  initialize streams"), so :func:`alpha_video_codecs` leaves it out.

(Synthetic frames: a shaded, anti-aliased figure on a transparent background, 25 frames.)

The default is **QTRLE**: the fastest on both versions, lossless with its alpha exact,
and QuickTime's own alpha codec, which editing and playout software reads most widely.
PNG is the choice where disk matters more than time (43 % of the size, 1.6-2.6 times
slower). FFV1 is smallest, but few QuickTime readers outside FFmpeg play it.

Timecode. Blender's FFMPEG output cannot carry the start timecode: it writes only the
scene's *static* metadata (File, Note, Date, Frame range, Scene, Hostname) into the
container, under those names, and FFmpeg's QuickTime muxer keeps none of them but the date
(it writes a ``tmcd`` timecode track only for a ``timecode`` key, which Blender never
sets). :func:`write_program_video` says so through ``report`` when given a ``start``.
"""

from __future__ import annotations

import functools
import os
import secrets
import struct
import tempfile
import zlib
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import bpy

from ...common.timecode import Rate, Timecode
from .report import Report, print_report

DEFAULT_CODEC = "QTRLE"
CONTAINER = "QUICKTIME"
SUFFIX = ".mov"
PRORES_ALPHA_PROFILE = "4444"
MAX_FPS = 32767  # RenderSettings.fps is a short
SCRATCH_SCENE = "Lucy program video"
FRAMES_PER_STRIP = 250
"""Image strip elements per strip: ``elements.append`` copies the whole array each time,
so one strip of n frames costs O(n^2) (20000 frames: 56 s); strips of 250 cost about 7 us
a frame."""


def _ffmpeg_output(scene: bpy.types.Scene) -> bpy.types.ImageFormatSettings:
    """``scene``'s image settings set to FFMPEG / QuickTime (5.0 has a media type first)."""
    image = scene.render.image_settings
    if hasattr(image, "media_type"):  # Blender 5.0: IMAGE, MULTI_LAYER_IMAGE or VIDEO
        image.media_type = "VIDEO"
    image.file_format = "FFMPEG"
    scene.render.ffmpeg.format = CONTAINER
    return image


def _set_codec(scene: bpy.types.Scene, codec: str) -> bool:
    """Set ``codec`` with RGBA output; whether Blender's RNA accepts RGBA for it."""
    scene.render.ffmpeg.codec = codec
    if codec == "PRORES":
        scene.render.ffmpeg.ffmpeg_prores_profile = PRORES_ALPHA_PROFILE
    try:
        scene.render.image_settings.color_mode = "RGBA"
    except TypeError:  # the enum, filtered by codec, offers no RGBA
        return False
    return True


def alpha_video_codecs() -> list[str]:
    """The ``ffmpeg.codec`` identifiers this Blender can write into a QuickTime (.mov)
    with alpha: those whose RNA enum of colour modes offers RGBA (ProRes with its 4444
    profile), kept only if Blender's FFMPEG output then opens and writes a one-frame .mov
    (VP9 is offered RGBA but refused in a .mov). In the codec enum's order; asked once
    per process, in a scratch scene."""
    return list(_probe_codecs())


@functools.cache
def _probe_codecs() -> tuple[str, ...]:
    enum = bpy.types.FFmpegSettings.bl_rna.properties["codec"].enum_items
    scene = bpy.data.scenes.new(SCRATCH_SCENE)
    try:
        _ffmpeg_output(scene)
        offered = [
            e.identifier for e in enum if e.identifier != "NONE" and _set_codec(scene, e.identifier)
        ]
    finally:
        bpy.data.scenes.remove(scene)
    with tempfile.TemporaryDirectory(prefix="lucy-codecs-") as folder:
        frame = Path(folder) / "probe.png"
        write_rgba_png(frame, 64, 36, (0, 0, 0, 0))
        return tuple(c for c in offered if _encodes(frame, Path(folder) / f"{c}{SUFFIX}", c))


def _encodes(frame: Path, out: Path, codec: str) -> bool:
    try:
        _encode([frame], Rate.FPS_25, out, codec)
    except RuntimeError:
        return False
    return out.stat().st_size > 0


def write_rgba_png(path: Path, width: int, height: int, rgba: tuple[int, int, int, int]):
    """A ``width`` x ``height`` (pixels) PNG of one straight-alpha 8-bit RGBA colour."""
    row = b"\0" + bytes(rgba) * width
    body = zlib.compress(row * height)

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data)
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", body)
    Path(path).write_bytes(png + chunk(b"IEND", b""))


def blender_fps(fps: Fraction) -> tuple[int, float]:
    """``(render.fps, render.fps_base)`` for an exact rate: ``fps / fps_base`` is it, and
    Blender's FFMPEG output derives the exact time base from them (30000/1001: 30000 and
    1001; 60000/1001, past ``fps``'s limit of 32767: 60 and 1.001, Blender's own preset,
    which it turns back into 60000/1001 exactly)."""
    numerator, denominator = fps.numerator, fps.denominator
    if numerator <= MAX_FPS:
        return numerator, float(denominator)
    if numerator % 1000 == 0 and numerator // 1000 <= MAX_FPS:
        return numerator // 1000, denominator / 1000
    raise ValueError(f"frame rate {fps} fps has no Blender fps / fps_base form")


def _png_size(path: Path) -> tuple[int, int] | None:
    """``(width, height)`` in pixels from a PNG's header, or None if not a PNG."""
    with open(path, "rb") as file:
        head = file.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def _frame_size(frames: Sequence[Path]) -> tuple[int, int]:
    """The frames' size in pixels; every PNG must have the first frame's size."""
    size = _png_size(frames[0])
    if size is None:  # another format Blender reads (OpenEXR...): ask Blender
        image = bpy.data.images.load(str(frames[0]), check_existing=False)
        try:
            size = tuple(image.size)
        finally:
            bpy.data.images.remove(image)
        if size[0] == 0:
            raise ValueError(f"frame 0 of the program video: {frames[0]} is not an image")
    for index, path in enumerate(frames):
        other = _png_size(path)
        if other is not None and other != size:
            raise ValueError(
                f"frame {index} of the program video: {path} is {other[0]}x{other[1]} "
                f"pixels, expected {size[0]}x{size[1]} like {frames[0]}"
            )
    return size


def _runs(frames: Sequence[Path]) -> list[tuple[Path, list[str]]]:
    """Consecutive frames in one folder, at most :data:`FRAMES_PER_STRIP`: ``(folder, file
    names)`` (an image strip's elements are file names in the strip's one folder)."""
    runs: list[tuple[Path, list[str]]] = []
    for path in frames:
        if runs and runs[-1][0] == path.parent and len(runs[-1][1]) < FRAMES_PER_STRIP:
            runs[-1][1].append(path.name)
        else:
            runs.append((path.parent, [path.name]))
    return runs


def _identity_colour(scene: bpy.types.Scene) -> None:
    scene.display_settings.display_device = "sRGB"
    view = scene.view_settings
    view.view_transform = "Standard"
    view.look = "None"
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_curve_mapping = False
    scene.render.dither_intensity = 0.0


def _build_scene(frames: Sequence[Path], rate: Rate, out: Path, codec: str):
    width, height = _frame_size(frames)
    scene = bpy.data.scenes.new(SCRATCH_SCENE)
    editor = scene.sequence_editor_create()
    strips = editor.strips if hasattr(editor, "strips") else editor.sequences  # 4.5: both
    start = 1
    for folder, names in _runs(frames):
        strip = strips.new_image(f"frames {start}", str(folder / names[0]), 1, start)
        for name in names[1:]:
            strip.elements.append(name)
        strip.alpha_mode = "STRAIGHT"
        start += len(names)
    scene.frame_start, scene.frame_end = 1, len(frames)
    render = scene.render
    render.resolution_x, render.resolution_y = width, height
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.fps, render.fps_base = blender_fps(rate.fps)
    render.use_sequencer = True
    render.use_compositing = False
    _identity_colour(scene)
    _ffmpeg_output(scene)
    if not _set_codec(scene, codec):
        bpy.data.scenes.remove(scene)
        raise ValueError(
            f"codec {codec!r} offers no alpha in a QuickTime in this Blender: expected one "
            f"of {', '.join(alpha_video_codecs())}"
        )
    render.image_settings.color_depth = "8"
    render.ffmpeg.audio_codec = "NONE"
    render.ffmpeg.use_autosplit = False
    render.use_file_extension = False
    render.filepath = str(out)
    return scene


def _encode(frames: Sequence[Path], rate: Rate, out: Path, codec: str) -> None:
    """Render ``frames`` into ``out`` (its final name: the caller owns the renaming)."""
    scene = _build_scene(frames, rate, out, codec)
    try:
        bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)


def _check_frames(frames: Sequence[Path]) -> list[Path]:
    frames = [Path(f).absolute() for f in frames]
    if not frames:
        raise ValueError("the program video needs at least one frame (got none)")
    for index, path in enumerate(frames):
        if not path.is_file():
            raise FileNotFoundError(
                f"frame {index} of the program video: {path} does not exist "
                "(expected an RGBA image file the render node wrote)"
            )
    return frames


def _temporary(out: Path) -> Path:
    """Create the temporary file beside ``out`` (so the folder is known to be writable
    before any rendering; its mode is the umask's, as the final file's will be); errors
    name the folder."""
    folder = out.parent
    partial = folder / f".{out.stem}.{os.getpid()}-{secrets.token_hex(4)}.partial{SUFFIX}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        partial.open("xb").close()
    except OSError as error:
        raise type(error)(
            f"program video {out}: cannot write in the folder {folder} ({error.strerror or error})"
        ) from error
    return partial


def write_program_video(
    frames: Sequence[Path],
    rate: Rate,
    out: Path,
    report: Report = print_report,
    *,
    start: Timecode | None = None,
    codec: str = DEFAULT_CODEC,
) -> Path:
    """Encode the RGBA frames (one path per due studio frame, in order; a frame the node
    skipped repeats the path of the one shown before it, so the video runs at the studio
    rate with no gap) into a QuickTime with alpha at ``rate`` (fractional rates exact:
    ``fps / fps_base``), with Blender's FFMPEG output and ``codec`` (one of
    :func:`alpha_video_codecs`; QuickTime Animation by default). Every frame must have the
    first one's size in pixels, which is the video's.

    Written under a temporary name in ``out``'s folder, then renamed: nothing
    half-written is ever under ``out``. ``start``, the timecode of the first frame, cannot
    go into the file (Blender's FFMPEG output writes no timecode; see the module
    docstring): a WARNING through ``report`` says so. Returns ``out``.

    Errors: no frames or a frame of another size (ValueError), a missing frame file
    (FileNotFoundError naming it and its index), a folder that cannot be written (the
    OSError naming it), ``out`` not a .mov or a codec without alpha (ValueError), a
    failed encode (RuntimeError naming ``out``).
    """
    out = Path(out).absolute()
    if out.suffix.lower() != SUFFIX:
        raise ValueError(f"program video {out}: expected a QuickTime file name ending {SUFFIX}")
    if not isinstance(rate, Rate):
        raise TypeError(f"rate must be a common.timecode.Rate, not {type(rate).__name__}")
    frames = _check_frames(frames)
    partial = _temporary(out)
    try:
        _encode(frames, rate, partial, codec)
        os.replace(partial, out)
    except RuntimeError as error:
        raise RuntimeError(
            f"program video {out}: Blender's FFMPEG output failed: {error}"
        ) from error
    finally:
        partial.unlink(missing_ok=True)
    shown = len({str(f) for f in frames})
    report(
        "INFO",
        f"program video {out}: {len(frames)} frames ({shown} distinct) at {rate} "
        f"fps, {codec} with alpha",
    )
    if start is not None:
        report(
            "WARNING",
            f"program video {out}: its first frame is {start} at {start.rate}, "
            "but Blender's FFMPEG output writes no timecode into a QuickTime file",
        )
    return out
