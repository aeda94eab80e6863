"""The program video: RGBA frames into a QuickTime with alpha by Blender's FFMPEG output,
read back twice: the file's own sample table (tests/movread.py: frame count, exact rate,
size, codec, 32-bit depth) and its pixels, decoded by Blender (a movie strip rendered to
8-bit RGBA PNGs, read by tests/pngread.py).

Tolerance: QuickTime Animation and PNG-in-MOV are lossless, so every channel of every
pixel, alpha included, must come back exactly (0 levels)."""

from __future__ import annotations

import os
import struct
import zlib
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from ...movread import read_video_track
from ...pngread import read_png

pytestmark = pytest.mark.blender

WIDTH, HEIGHT = 64, 36  # pixels
TOLERANCE = 0  # levels of 255, every channel: the codecs tested are lossless
# (left half, right half) straight-alpha RGBA: opaque, half, clear and a quarter alpha
COLOURS = {
    "a": ((255, 0, 0, 255), (0, 0, 255, 255)),
    "b": ((0, 255, 0, 128), (255, 255, 255, 255)),
    "c": ((0, 0, 255, 0), (10, 20, 30, 200)),
    "d": ((200, 100, 50, 64), (0, 0, 0, 0)),
}


def _picture(name: str) -> np.ndarray:
    left, right = COLOURS[name]
    image = np.zeros((HEIGHT, WIDTH, 4), dtype=np.uint8)
    image[:, : WIDTH // 2] = left
    image[:, WIDTH // 2 :] = right
    return image


def _write_png(path: Path, image: np.ndarray) -> Path:
    """An 8-bit RGBA PNG, top row first (the test's own writer, not the module's)."""
    height, width, _ = image.shape
    raw = b"".join(b"\0" + image[y].tobytes() for y in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )
    return path


@pytest.fixture
def frames(tmp_path) -> tuple[list[Path], list[str]]:
    """Six due frames: a, b, b (a frame skipped: b repeats), c, d, and d's file in
    another folder (two image strips)."""
    folder = tmp_path / "frames"
    folder.mkdir()
    files = {
        n: _write_png(folder / f"10_00_00_0{i}.png", _picture(n)) for i, n in enumerate("abcd")
    }
    other = tmp_path / "elsewhere"
    other.mkdir()
    moved = _write_png(other / "10_00_00_05.png", _picture("a"))
    names = ["a", "b", "b", "c", "d", "a"]
    return [files["a"], files["b"], files["b"], files["c"], files["d"], moved], names


def _decode(bpy, movie: Path, folder: Path, frames: range | None = None) -> list[np.ndarray]:
    """The frames of ``movie`` (``frames``: 1-based; default every frame) as uint8 RGBA
    (height, width, 4): Blender's FFMPEG input, a movie strip in a scene of its own
    rendered to 8-bit RGBA PNGs with the identity colour pipeline."""
    scene = bpy.data.scenes.new("decode")
    try:
        editor = scene.sequence_editor_create()
        strips = editor.strips if hasattr(editor, "strips") else editor.sequences
        strip = strips.new_movie("movie", str(movie), 1, 1)
        # ``duration`` from Blender 5.1 (``frame_final_duration`` is deprecated there)
        length = strip.duration if hasattr(strip, "duration") else strip.frame_final_duration
        frames = frames or range(1, length + 1)
        scene.frame_start, scene.frame_end = frames.start, frames.stop - 1
        render = scene.render
        render.resolution_x, render.resolution_y = WIDTH, HEIGHT
        render.resolution_percentage = 100
        render.dither_intensity = 0.0
        scene.view_settings.view_transform = "Standard"
        image = render.image_settings
        if hasattr(image, "media_type"):
            image.media_type = "IMAGE"
        image.file_format, image.color_mode, image.color_depth = "PNG", "RGBA", "8"
        render.filepath = str(folder / "frame_####")
        bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)
    return [read_png(p) for p in sorted(folder.glob("frame_*.png"))]


def _write(ext_module, *args, **kwargs):
    lines = []
    path = ext_module("addon.blender.program_video").write_program_video(
        *args, report=lambda level, message: lines.append((level, message)), **kwargs
    )
    return path, lines


def test_alpha_codecs_come_from_blender(ext_module):
    program_video = ext_module("addon.blender.program_video")
    codecs = program_video.alpha_video_codecs()
    # measured on 4.5 and 5.0: these take RGBA and open a .mov; VP9 takes RGBA but no .mov
    assert {"QTRLE", "PNG", "FFV1", "HUFFYUV", "PRORES"} <= set(codecs)
    assert "WEBM" not in codecs and "H264" not in codecs and "NONE" not in codecs
    assert program_video.DEFAULT_CODEC in codecs


@pytest.mark.parametrize("codec, fourcc", [("QTRLE", "rle "), ("PNG", "png ")])
def test_frames_come_back_with_alpha_at_the_exact_rate(
    bpy, ext_module, empty_scene, frames, tmp_path, codec, fourcc
):
    timecode = ext_module("common.timecode")
    files, names = frames
    out = tmp_path / "program" / "take.mov"  # a folder that does not exist yet
    path, lines = _write(ext_module, files, timecode.Rate.FPS_29_97_DF, out, codec=codec)
    assert path == out and out.is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == ["take.mov"]  # no partial left
    assert [level for level, _ in lines] == ["INFO"]
    assert "6 frames (5 distinct)" in lines[0][1]

    track = read_video_track(out)
    assert (track.codec, track.width, track.height) == (fourcc, WIDTH, HEIGHT)
    assert track.depth == 32  # the sample description declares an alpha channel
    assert track.frames == len(names)
    assert track.rate == Fraction(30000, 1001)  # exactly, not 29.97

    decoded = _decode(bpy, out, tmp_path / "decoded")
    assert len(decoded) == len(names)
    for index, (image, name) in enumerate(zip(decoded, names, strict=True)):
        difference = np.abs(image.astype(int) - _picture(name).astype(int))
        assert difference.max() <= TOLERANCE, f"frame {index} ({name}): {difference.max()}"
    # the repeated frame is the frame shown before it, pixel for pixel
    assert (decoded[1] == decoded[2]).all()
    mode = out.stat().st_mode & 0o777
    assert mode == 0o666 & ~_umask()  # an ordinary file, not a private temporary's 0600


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_a_long_video_crosses_strips(bpy, ext_module, empty_scene, frames, tmp_path):
    """More frames than one image strip holds: the count, and the frames either side of
    the first strip's end, in order."""
    program_video = ext_module("addon.blender.program_video")
    per_strip = program_video.FRAMES_PER_STRIP
    files, names = frames
    count = per_strip + 10
    sequence = [i % 5 for i in range(count)]  # a, b, b, c, d over and over (one folder)
    out = tmp_path / "long.mov"
    _write(ext_module, [files[i] for i in sequence], ext_module("common.timecode").Rate.FPS_50, out)
    assert read_video_track(out).frames == count
    around = range(per_strip - 1, per_strip + 3)  # 1-based: the last two of strip 1, two after
    decoded = _decode(bpy, out, tmp_path / "decoded", around)
    for frame, image in zip(around, decoded, strict=True):
        expected = _picture(names[sequence[frame - 1]])
        assert (image == expected).all(), f"frame {frame}"


@pytest.mark.parametrize(
    "spelling, fps",
    [("59.94df", Fraction(60000, 1001)), ("23.976", Fraction(24000, 1001)), ("50", 50)],
)
def test_every_rate_is_exact_in_the_file(ext_module, empty_scene, frames, tmp_path, spelling, fps):
    rate = ext_module("common.timecode").Rate.parse(spelling)
    out = tmp_path / f"{spelling}.mov"
    _write(ext_module, frames[0][:2], rate, out)
    track = read_video_track(out)
    assert track.frames == 2
    assert track.rate == fps


def _settings(scene) -> dict:
    render = scene.render
    image = render.image_settings
    return {
        "name": scene.name,
        "engine": render.engine,
        "size": (render.resolution_x, render.resolution_y, render.resolution_percentage),
        "fps": (render.fps, render.fps_base),
        "filepath": render.filepath,
        "image": (image.file_format, image.color_mode, image.color_depth),
        "ffmpeg": (render.ffmpeg.format, render.ffmpeg.codec),
        "frames": (scene.frame_start, scene.frame_end, scene.frame_current),
        "view": (scene.view_settings.view_transform, scene.view_settings.exposure),
        "dither": render.dither_intensity,
        "sequencer": scene.sequence_editor is not None,
    }


def test_the_callers_scene_is_untouched(bpy, ext_module, empty_scene, frames, tmp_path):
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 320, 180
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.render.filepath = str(tmp_path / "mine_")
    scene.render.image_settings.file_format = "JPEG"
    scene.frame_start, scene.frame_end, scene.frame_current = 10, 20, 15
    scene.view_settings.view_transform = "AgX" if "AgX" in _views(scene) else "Filmic"
    before = _settings(scene)
    scenes = sorted(s.name for s in bpy.data.scenes)
    timecode = ext_module("common.timecode")
    _write(ext_module, frames[0], timecode.Rate.FPS_25, tmp_path / "v.mov")
    ext_module("addon.blender.program_video").alpha_video_codecs()
    assert bpy.context.scene == scene
    assert _settings(scene) == before
    assert sorted(s.name for s in bpy.data.scenes) == scenes  # the scratch scene is gone


def _views(scene) -> set[str]:
    enum = scene.view_settings.bl_rna.properties["view_transform"].enum_items
    return {e.identifier for e in enum}


def test_the_start_timecode_is_said_to_be_missing(ext_module, empty_scene, frames, tmp_path):
    timecode = ext_module("common.timecode")
    start = timecode.Timecode.parse("10:00:00;00", "29.97df")
    _, lines = _write(ext_module, frames[0][:1], start.rate, tmp_path / "v.mov", start=start)
    warnings = [message for level, message in lines if level == "WARNING"]
    assert len(warnings) == 1
    assert "10:00:00;00" in warnings[0] and "no timecode" in warnings[0]


def test_a_missing_frame_is_named(ext_module, empty_scene, frames, tmp_path):
    files = list(frames[0])
    files[3] = files[3].with_name("10_00_00_99.png")
    rate = ext_module("common.timecode").Rate.FPS_25
    out = tmp_path / "out" / "v.mov"
    with pytest.raises(
        FileNotFoundError, match=r"frame 3 of the program video: .*10_00_00_99\.png"
    ):
        _write(ext_module, files, rate, out)
    assert not out.exists()


def test_an_unwritable_folder_is_named(ext_module, empty_scene, frames, tmp_path):
    rate = ext_module("common.timecode").Rate.FPS_25
    # /sys refuses new files even to root (CI runs as root, which a chmod would not stop)
    with pytest.raises(PermissionError, match=r"cannot write in the folder /sys"):
        _write(ext_module, frames[0], rate, Path("/sys/lucy-program.mov"))
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(OSError, match=rf"cannot write in the folder {blocker}"):
        _write(ext_module, frames[0], rate, blocker / "v.mov")


def test_bad_requests_leave_nothing_behind(ext_module, empty_scene, frames, tmp_path):
    rate = ext_module("common.timecode").Rate.FPS_25
    out_dir = tmp_path / "out"
    with pytest.raises(ValueError, match=r"'H264' offers no alpha"):
        _write(ext_module, frames[0], rate, out_dir / "v.mov", codec="H264")
    assert list(out_dir.iterdir()) == []  # the temporary file is removed too
    with pytest.raises(ValueError, match=r"ending \.mov"):
        _write(ext_module, frames[0], rate, out_dir / "v.mp4")
    with pytest.raises(ValueError, match="at least one frame"):
        _write(ext_module, [], rate, out_dir / "v.mov")
    small = _write_png(tmp_path / "small.png", np.zeros((18, 32, 4), dtype=np.uint8))
    with pytest.raises(ValueError, match=r"frame 1 .*small\.png is 32x18 pixels, expected 64x36"):
        _write(ext_module, [frames[0][0], small], rate, out_dir / "v.mov")
    assert list(out_dir.iterdir()) == []
