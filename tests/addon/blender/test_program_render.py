"""The render node's picture (``addon/blender/program_render.py``): fill and key with
straight alpha, key blue exact, the PNG and EXR written atomically, failures named."""

from __future__ import annotations

import math
import os
import resource
import signal
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest

from ...pngread import read_png

pytestmark = pytest.mark.blender

SMALL = (160, 90)  # pixels: small enough to be quick, big enough for Lucy's bones


@pytest.fixture
def program(bpy, lucy_rig, ext_module):
    """Lucy in a new file, framed and lit as ``lucy render`` does; the module."""
    render_setup = ext_module("addon.blender.render_setup")
    render_setup.setup_render(bpy.context.scene, render_setup.RenderOptions(transparent=True))
    return ext_module("addon.blender.program_render")


def _renderer(bpy, program, **options):
    options = program.ProgramOptions(**{"resolution": SMALL, **options})
    scene = bpy.context.scene
    program.setup_program_render(scene, options)
    renderer = program.ProgramRenderer(scene.name, options)
    stages = renderer.render()
    assert set(stages) == {"depsgraph", "render"}
    assert all(0 <= seconds < 60 for seconds in stages.values())
    return renderer


def _corners(image: np.ndarray) -> np.ndarray:
    return np.stack([image[0, 0], image[0, -1], image[-1, 0], image[-1, -1]])


def test_transparent_fill_and_key_with_straight_alpha(bpy, program):
    renderer = _renderer(bpy, program, samples=5)  # anti-aliased: edges partly covered
    image = renderer.pixels()
    assert image.shape == (SMALL[1], SMALL[0], 4) and image.dtype == np.uint8
    alpha = image[..., 3].astype(int)
    assert (_corners(image)[:, 3] == 0).all()
    assert (alpha == 0).mean() > 0.5  # most of the frame is background
    assert (alpha == 255).sum() > 80  # the bones, fully covering their pixels
    # straight alpha: an edge pixel's colour is the bone's, not scaled down by its alpha
    # (premultiplied, a pixel a quarter covered would have RGB at most a quarter of 255)
    rgb = image[..., :3].astype(int)
    faint = (alpha > 0) & (alpha < 64)
    assert faint.sum() > 20
    assert np.median(rgb[faint].max(axis=1)) > 80
    assert (rgb[faint].max(axis=1) > alpha[faint]).mean() > 0.9


def test_key_blue_background_is_exact(bpy, program):
    renderer = _renderer(bpy, program, background="key-blue", samples=5)
    image = renderer.pixels()
    assert (_corners(image) == (0, 0, 255, 255)).all()
    assert (image[..., 3] == 255).all()  # no transparency anywhere
    key = (image == (0, 0, 255, 255)).all(axis=2)
    assert 0.5 < key.mean() < 0.99  # key blue around her, and she is in it
    assert (image[~key][:, 0] > 100).sum() > 100  # bone-coloured, not blue


def test_png_decodes_to_the_pixels_and_to_blenders_own_png(bpy, program, tmp_path):
    renderer = _renderer(bpy, program, samples=5)
    path = tmp_path / "01_00_00_00.png"
    seconds = renderer.write(path)
    assert 0 < seconds < 10
    written = read_png(path)
    assert np.array_equal(written, renderer.pixels())
    # the same picture Blender's PNG writer makes of the Render Result (colour managed)
    own = tmp_path / "blender.png"
    result = next(i for i in bpy.data.images if i.type == "RENDER_RESULT")
    result.save_render(str(own), scene=bpy.context.scene)
    assert np.array_equal(read_png(own), written)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["01_00_00_00.png", "blender.png"]


def test_the_pose_changes_the_picture(bpy, program, lucy_rig):
    renderer = _renderer(bpy, program)
    before = renderer.pixels().copy()
    bone = lucy_rig.pose.bones[0]
    bone.rotation_mode = "QUATERNION"
    bone.rotation_quaternion = (math.cos(0.3), 0.0, 0.0, math.sin(0.3))  # 0.6 rad about z
    renderer.render()
    assert not np.array_equal(renderer.pixels(), before)


def _exr_channels(data: bytes) -> dict[str, int]:
    """OpenEXR header's ``channels`` attribute: name -> pixel type (1 half, 2 float)."""
    assert data[:4] == b"\x76\x2f\x31\x01"  # the OpenEXR magic number
    at = data.index(b"channels\x00chlist\x00") + len(b"channels\x00chlist\x00")
    size = struct.unpack_from("<i", data, at)[0]
    pos, end, channels = at + 4, at + 4 + size, {}
    while pos < end and data[pos] != 0:
        name_end = data.index(b"\x00", pos)
        name = data[pos:name_end].decode()
        channels[name] = struct.unpack_from("<i", data, name_end + 1)[0]
        pos = name_end + 1 + 16
    return channels


def test_exr_is_written_rgba_half(bpy, program, tmp_path):
    renderer = _renderer(bpy, program, file_format="OPEN_EXR")
    path = tmp_path / "frame.exr"
    renderer.write(path)
    assert _exr_channels(path.read_bytes()) == {"A": 1, "B": 1, "G": 1, "R": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["frame.exr"]
    assert bpy.context.scene.render.image_settings.file_format == "OPEN_EXR"


def _unwritable_folders(tmp_path: Path) -> list[Path]:
    """Folders no file can be made in: procfs refuses even root; a read-only folder
    refuses everyone but root."""
    folders = [Path("/proc/self")]
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o555)
        folders.append(locked)
    return folders


def test_unwritable_or_missing_folder_names_the_path(bpy, program, tmp_path):
    renderer = _renderer(bpy, program)
    for folder in _unwritable_folders(tmp_path):
        path = folder / "frame.png"
        with pytest.raises(OSError, match=str(path)):
            renderer.write(path)
        assert not path.exists()
        assert not list(folder.glob(".frame.png*"))
    missing = tmp_path / "no-such-folder" / "frame.png"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        renderer.write(missing)
    assert not missing.parent.exists()  # never created (Blender's writer would have)


def test_disk_full_leaves_the_last_frame_whole(bpy, program, tmp_path):
    """A write that runs out of room part way (the file size limit stands in for a full
    disk: the write fails with EFBIG after the limit) leaves the frame already there
    as it was, and no temporary file."""
    renderer = _renderer(bpy, program)
    path = tmp_path / "frame.png"
    renderer.write(path)
    whole = path.read_bytes()
    bone = bpy.context.scene.objects["Lucy"].pose.bones[0]
    bone.rotation_mode = "QUATERNION"
    bone.rotation_quaternion = (math.cos(0.3), math.sin(0.3), 0.0, 0.0)
    renderer.render()
    renderer.pixels()  # read back before the limit: only the frame's write meets it
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (len(whole) // 2, limit[1]))
    try:
        with pytest.raises(OSError, match=str(path)) as raised:
            renderer.write(path)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
        signal.signal(signal.SIGXFSZ, previous)
    assert "the frame was not written" in str(raised.value)
    assert path.read_bytes() == whole
    assert [p.name for p in tmp_path.iterdir()] == ["frame.png"]


def _scratch_folders(program) -> set[Path]:
    places = {Path("/dev/shm"), Path(tempfile.gettempdir())}
    return {
        p for place in places if place.is_dir() for p in place.glob(program.SCRATCH_PREFIX + "*")
    }


def test_many_writes_leave_only_the_frames(bpy, program, tmp_path):
    scratch = _scratch_folders(program)
    renderer = _renderer(bpy, program)
    for name in ("a.png", "b.png", "a.png"):  # the last one replaces a frame
        renderer.write(tmp_path / name)
    exr = program.ProgramRenderer(
        bpy.context.scene.name, program.ProgramOptions(resolution=SMALL, file_format="OPEN_EXR")
    )
    exr.render()
    exr.write(tmp_path / "c.exr")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png", "c.exr"]
    assert _scratch_folders(program) <= scratch  # Blender's scratch writes are gone too
    assert np.array_equal(read_png(tmp_path / "a.png"), read_png(tmp_path / "b.png"))


def test_eevee_renders(bpy, program):
    renderer = _renderer(bpy, program, engine="eevee", resolution=(64, 36))
    assert "EEVEE" in bpy.context.scene.render.engine
    image = renderer.pixels()
    assert image.shape == (36, 64, 4)
    assert (_corners(image)[:, 3] == 0).all()
    assert (image[..., 3] > 128).sum() > 20


def test_setup_is_standard_and_bare(bpy, program):
    _renderer(bpy, program, samples=6)
    scene = bpy.context.scene
    render = scene.render
    assert render.engine == "BLENDER_WORKBENCH"
    assert scene.display.render_aa == "8"  # the lowest drawing at least 6 samples
    assert (render.resolution_x, render.resolution_y, render.resolution_percentage) == (
        *SMALL,
        100,
    )
    assert scene.view_settings.view_transform == "Standard"
    assert render.dither_intensity == 0.0
    assert not render.use_compositing and not render.use_sequencer
    assert not render.use_stamp and not render.use_stamp_date


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"engine": "cycles"},
            "engine 'cycles' is not one of the allowed values: workbench, eevee",
        ),
        ({"background": "green"}, "background 'green' .*transparent, key-blue"),
        ({"file_format": "JPEG"}, "file_format 'JPEG' .*PNG, OPEN_EXR"),
        ({"resolution": (0, 270)}, r"resolution \(0, 270\) is not \(width, height\)"),
        ({"samples": 0}, "samples 0 is not a whole number of at least 1"),
        ({"samples": 33}, r"samples 33 is more than Workbench draws \(1 to 32\)"),
    ],
)
def test_bad_options_are_named(bpy, ext_module, options, message):
    program = ext_module("addon.blender.program_render")
    with pytest.raises(ValueError, match=message):
        program.setup_program_render(bpy.context.scene, program.ProgramOptions(**options))
    with pytest.raises(ValueError, match=message):
        program.ProgramRenderer("Scene", program.ProgramOptions(**options))


def test_pixels_before_a_render_is_refused(bpy, program):
    options = program.ProgramOptions(resolution=SMALL)
    renderer = program.ProgramRenderer(bpy.context.scene.name, options)
    with pytest.raises(RuntimeError, match="nothing rendered yet"):
        renderer.pixels()
    with pytest.raises(KeyError, match="no scene named 'Elsewhere'"):
        program.ProgramRenderer("Elsewhere", options).render()
