"""The render node's picture: one frame of the scene rendered for program output, its
stage costs timed, and written so that nothing is ever half-written under a final name.

Fill and key in one RGBA picture with straight alpha: the PNG's alpha is the key and its
RGB is not premultiplied. The background is transparent (alpha 0) or key blue, exactly
(0, 0, 255) with alpha 255 (the Standard view transform, no look, exposure 0, gamma 1, no
dither). An OpenEXR frame is RGBA half float, scene-linear and, as OpenEXR files are,
premultiplied.

Where one frame's time goes, on a CPU without a GPU (Blender draws through Mesa's llvmpipe
software rasteriser, bpy 5.0.1; ``bench/render_node_frame.py``, ``docs/bench-render-frame.md``):
Workbench draws the whole scene once per anti-aliasing sample, so its default 8 samples
cost 8 draws; a draw of Lucy at 480x270 is tens of ms on that CPU. Here one sample
(``samples=1``: Workbench's AA off) is the default, the lowest setting and the only one
near the 80 ms frame at 480x270; ``samples`` 5, 8, 11, 16 or 32 buy smooth edges at a draw
each. The PNG is encoded here (zlib level :data:`PNG_ZLIB_LEVEL`, the Up filter) from the
same pixels :meth:`ProgramRenderer.pixels` returns, read back once per render through an
uncompressed Targa file in a scratch folder, instead of by Blender's own PNG writer: that
costs as much as the read-back and the encoding together (which NDI needs anyway), creates
missing folders, and returns without an error from a short write.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import struct
import tempfile
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from .render_setup import eevee_engine_id, key_world

ENGINES = ("workbench", "eevee")
BACKGROUNDS = ("transparent", "key-blue")
FILE_FORMATS = ("PNG", "OPEN_EXR")
# Workbench's anti-aliasing settings by the samples they draw ("OFF": one sample).
WORKBENCH_AA = ((1, "OFF"), (5, "5"), (8, "8"), (11, "11"), (16, "16"), (32, "32"))
PNG_ZLIB_LEVEL = 1  # zlib's fastest: measured in bench/render_node_frame.py
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_TGA_HEADER = 18  # bytes before the pixels of an uncompressed Targa without an image id


@dataclass(frozen=True)
class ProgramOptions:
    """How the render node renders: ``engine`` "workbench" | "eevee"; ``resolution``
    (width, height) pixels; ``background`` "transparent" (film transparent, straight
    alpha) | "key-blue" (exactly (0, 0, 255), alpha 255); ``samples`` per pixel (EEVEE's
    anti-aliasing samples; Workbench: the lowest of its settings drawing at least that
    many, 1 to 32); ``file_format`` "PNG" (RGBA 8-bit) | "OPEN_EXR" (RGBA half)."""

    engine: str = "workbench"
    resolution: tuple[int, int] = (480, 270)
    background: str = "transparent"
    samples: int = 1
    file_format: str = "PNG"


def _one_of(name: str, value, allowed: tuple) -> None:
    if value not in allowed:
        raise ValueError(
            f"{name} {value!r} is not one of the allowed values: {', '.join(map(str, allowed))}"
        )


def workbench_aa(samples: int) -> str:
    """Workbench's ``render_aa`` setting for ``samples``: the lowest that draws at least
    that many samples per pixel (1: "OFF", 2 to 5: "5", ... up to 32)."""
    for count, setting in WORKBENCH_AA:
        if samples <= count:
            return setting
    raise ValueError(f"samples {samples} is more than Workbench draws (1 to 32)")


def check_options(options: ProgramOptions) -> None:
    """Raise ``ValueError`` naming the first option out of its allowed values."""
    _one_of("engine", options.engine, ENGINES)
    _one_of("background", options.background, BACKGROUNDS)
    _one_of("file_format", options.file_format, FILE_FORMATS)
    size = options.resolution
    if (
        len(size) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in size)
        or min(size) < 1
        or max(size) > 16384
    ):
        raise ValueError(
            f"resolution {size!r} is not (width, height) in whole pixels, 1 to 16384 each"
        )
    if not isinstance(options.samples, int) or options.samples < 1:
        raise ValueError(f"samples {options.samples!r} is not a whole number of at least 1")
    if options.engine == "workbench":
        workbench_aa(options.samples)


def _apply_format(image, file_format: str) -> None:
    """The scene's output image settings for ``file_format``: PNG RGBA 8-bit, or OpenEXR
    RGBA half (ZIP lossless)."""
    image.file_format = file_format
    image.color_mode = "RGBA"
    if file_format == "PNG":
        image.color_depth = "8"
    else:
        image.color_depth = "16"
        image.exr_codec = "ZIP"


def _no_metadata(render) -> None:
    """No stamp burnt into the picture and no date, time or render time in the file:
    two nodes rendering the same pose write the same bytes."""
    render.use_stamp = False
    for name in dir(render):
        if name.startswith("use_stamp_") and not name.startswith("use_stamp_labels"):
            with contextlib.suppress(AttributeError, TypeError):
                setattr(render, name, False)


def setup_program_render(scene: bpy.types.Scene, options: ProgramOptions) -> None:
    """Configure ``scene`` once for program output: the engine, the resolution at 100%,
    the film (transparent, or key blue from the key world), colour management Standard so
    key blue stays exactly (0, 0, 1), no compositor or sequencer pass, no stamp or
    metadata, and the output format. The camera and the lights are the scene's.
    Raise ``ValueError`` naming the option and its allowed values."""
    check_options(options)
    render = scene.render
    render.engine = "BLENDER_WORKBENCH" if options.engine == "workbench" else eevee_engine_id()
    render.resolution_x, render.resolution_y = options.resolution
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.film_transparent = options.background == "transparent"
    render.dither_intensity = 0.0
    render.use_compositing = False  # nothing to composite: the picture is the render
    render.use_sequencer = False
    render.use_border = False
    _no_metadata(render)
    _apply_format(render.image_settings, options.file_format)
    scene.display_settings.display_device = "sRGB"
    view = scene.view_settings
    view.view_transform = "Standard"
    view.look = "None"
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_curve_mapping = False
    scene.world = key_world()  # key blue for camera rays and Workbench's background
    if options.engine == "workbench":
        scene.display.render_aa = workbench_aa(options.samples)
        shading = scene.display.shading
        shading.light = "STUDIO"
        shading.color_type = "MATERIAL"
        shading.show_shadows = False
        shading.show_cavity = False
        shading.show_object_outline = False
    else:
        scene.eevee.taa_render_samples = options.samples


def _decode_targa(data: bytes, source: str) -> np.ndarray:
    """(H, W, 4) uint8 RGBA, top row first, from an uncompressed 32-bit Targa file's bytes
    (BGRA, bottom row first unless its descriptor says top-left); a short or foreign file
    is an ``OSError`` naming ``source`` (what the bytes are)."""
    if len(data) < _TGA_HEADER or data[1] != 0 or data[2] != 2 or data[16] != 32:
        raise OSError(errno.EIO, "not an uncompressed 32-bit Targa file", source)
    width, height = struct.unpack_from("<HH", data, 12)
    start = _TGA_HEADER + data[0]
    if len(data) < start + width * height * 4:
        raise OSError(errno.EIO, f"short Targa file ({len(data)} bytes)", source)
    bgra = np.frombuffer(data, np.uint8, count=width * height * 4, offset=start)
    rgba = bgra.reshape(height, width, 4)[..., [2, 1, 0, 3]]
    return rgba if data[17] & 0x20 else rgba[::-1].copy()


def encode_png(rgba: np.ndarray, level: int = PNG_ZLIB_LEVEL) -> bytes:
    """A PNG file (RGBA 8-bit, straight alpha as given) of ``rgba`` (H, W, 4) uint8, top
    row first: every row Up-filtered (its difference from the row above), zlib ``level``."""
    height, width, channels = rgba.shape
    if channels != 4 or rgba.dtype != np.uint8:
        raise ValueError(f"expected (H, W, 4) uint8 pixels, got {rgba.shape} {rgba.dtype}")
    rows = np.ascontiguousarray(rgba).reshape(height, width * 4)
    filtered = np.empty((height, width * 4 + 1), np.uint8)
    filtered[:, 0] = 2  # the Up filter; the first row's "above" is zeros
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # wraps modulo 256, as PNG does

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body)
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    idat = zlib.compress(filtered.tobytes(), level)
    return _PNG_SIGNATURE + chunk(b"IHDR", header) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary name in the same folder, then
    ``os.replace``: ``path`` is the whole file or untouched. A failure (missing or
    unwritable folder, disk full) removes the temporary file and raises the ``OSError``
    subclass it was, naming ``path``."""
    path = Path(path)
    partial = path.with_name(f".{path.name}.{os.getpid()}-{threading.get_ident()}.partial")
    try:
        with open(partial, "wb") as stream:
            stream.write(data)
        os.replace(partial, path)
    except OSError as error:
        with contextlib.suppress(OSError):
            partial.unlink()
        reason = error.strerror or str(error)
        raise type(error)(
            error.errno or errno.EIO, f"{reason}; the frame was not written", str(path)
        ) from error


SCRATCH_PREFIX = "lucy-program-"


@contextlib.contextmanager
def _scratch_folder() -> Iterator[Path]:
    """A private folder for one of Blender's own file writes, in memory where Linux has
    it, removed with what it holds on the way out."""
    shm = Path("/dev/shm")
    base = str(shm) if shm.is_dir() and os.access(shm, os.W_OK) else None
    folder = tempfile.mkdtemp(prefix=SCRATCH_PREFIX, dir=base)
    try:
        yield Path(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


class ProgramRenderer:
    """Renders one scene for program output, a frame at a time; holds the scene's name,
    never a ``bpy`` reference (one across an undo or a file load would dangle).

    Stage costs are wall-clock seconds (``time.perf_counter``)."""

    def __init__(self, scene_name: str, options: ProgramOptions) -> None:
        check_options(options)
        self.scene_name = scene_name
        self.options = options
        self._rendered = False
        self._pixels: np.ndarray | None = None

    def _scene(self) -> bpy.types.Scene:
        scene = bpy.data.scenes.get(self.scene_name)
        if scene is None:
            have = ", ".join(s.name for s in bpy.data.scenes)
            raise KeyError(f"no scene named {self.scene_name!r} (this file has: {have})")
        return scene

    @staticmethod
    def _render_result() -> bpy.types.Image:
        return next(i for i in bpy.data.images if i.type == "RENDER_RESULT")

    def render(self) -> dict[str, float]:
        """Render the scene as it is now into the Render Result. Returns seconds per
        stage: ``depsgraph`` (evaluating what changed since the last frame, the pose
        written, in the view layer's depsgraph) and ``render`` (``bpy.ops.render.render``:
        the render's own depsgraph, the engine's draws, the Render Result)."""
        scene = self._scene()
        context = bpy.context
        layer = context.view_layer if context.scene == scene else scene.view_layers[0]
        start = time.perf_counter()
        layer.update()
        evaluated = time.perf_counter()
        self._rendered = False
        self._pixels = None
        result = bpy.ops.render.render(write_still=False, scene=scene.name)
        if "FINISHED" not in result:
            raise RuntimeError(f"rendering scene {scene.name!r} did not finish: {result}")
        self._rendered = True
        return {"depsgraph": evaluated - start, "render": time.perf_counter() - evaluated}

    def _saved_by_blender(self, name: str, file_format: str) -> bytes:
        """The bytes of the Render Result (its colour management applied) as Blender
        writes it as ``file_format``, through a scratch folder; a write it did not make
        is an ``OSError``."""
        if not self._rendered:
            raise RuntimeError("nothing rendered yet: call render() first")
        with _scratch_folder() as folder:
            target = folder / name
            self._save_render(target, file_format)
            if not target.is_file() or target.stat().st_size == 0:
                raise OSError(errno.EIO, "Blender wrote nothing", str(target))
            return target.read_bytes()

    def _save_render(self, target: Path, file_format: str) -> None:
        scene = self._scene()
        image = scene.render.image_settings
        try:
            if file_format == "TARGA_RAW":
                image.file_format = "TARGA_RAW"
                image.color_mode = "RGBA"
            else:
                _apply_format(image, file_format)
            self._render_result().save_render(str(target), scene=scene)
        except RuntimeError as error:
            message = f"Blender could not save the render: {error}"
            raise OSError(errno.EIO, message, str(target)) from error
        finally:
            _apply_format(image, self.options.file_format)

    def pixels(self, read_again: bool = False) -> np.ndarray:
        """The last render as (H, W, 4) uint8 RGBA, straight alpha, top row first (for NDI).
        Cost, once per render (then cached; ``read_again`` reads it back anyway, as the
        bench does to time it): Blender writes the Render Result as an uncompressed Targa
        file into a scratch folder in memory and numpy reads it back, 10-20 ms at 480x270
        on the bench's shared 2-core CPU, ten times that at 1920x1080 (the Render
        Result's pixels are not readable from Python in a headless Blender)."""
        if self._pixels is None or read_again:
            data = self._saved_by_blender("frame.tga", "TARGA_RAW")
            self._pixels = _decode_targa(data, "the Render Result read back")
            self._pixels.flags.writeable = False
        return self._pixels

    def write(self, path: Path) -> float:
        """Save the last render at ``path`` in the options' format, atomically (a
        temporary name in the same folder, then ``os.replace``; the folder is never
        created). Raises an ``OSError`` (or a subclass) naming ``path`` on failure.
        Returns seconds (wall clock), the pixels' read-back included when this render's
        were not read yet."""
        start = time.perf_counter()
        if self.options.file_format == "PNG":
            data = encode_png(self.pixels())
        else:
            data = self._saved_by_blender("frame.exr", "OPEN_EXR")
        write_atomically(Path(path), data)
        return time.perf_counter() - start
