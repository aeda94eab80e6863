"""`lucy render`: EEVEE, Lucy over pure key blue (or transparent), checked pixel by pixel."""

from __future__ import annotations

import numpy as np
import pytest

from ...conftest import run_lucy
from ...pngread import read_png

pytestmark = pytest.mark.blender


def _corners(image: np.ndarray) -> np.ndarray:
    return np.stack([image[0, 0], image[0, -1], image[-1, 0], image[-1, -1]])


def test_render_is_key_blue_with_lucy_in_it(built_rig_file, tmp_path):
    out = tmp_path / "frames"
    result = run_lucy(
        "render",
        str(built_rig_file),
        "--out",
        str(out),
        "--frames",
        "1:1",
        "--resolution",
        "192x108",
    )
    assert result.returncode == 0, result.stderr[-2000:]
    image = read_png(out / "lucy_0001.png")
    assert image.shape == (108, 192, 3)
    assert (_corners(image) == (0, 0, 255)).all()  # exact key blue: Standard, no dither
    is_key = (image == (0, 0, 255)).all(axis=2)
    lucy = ~is_key
    assert lucy.sum() > 200  # she is in the frame
    # her pixels are bone-coloured, not blue: where she covers a whole pixel (not an
    # anti-aliased edge over the key) red is at least as strong as blue
    pixels = image.astype(int)
    bone = lucy & (pixels[..., 0] > 100) & (pixels[..., 1] > 100)
    assert bone.sum() > 300
    assert (bone & (pixels[..., 0] >= pixels[..., 2])).sum() > 100
    # framed: she is near the centre and fits inside the picture
    rows, cols = np.nonzero(lucy)
    assert rows.min() > 0 and rows.max() < 107
    assert 50 < cols.mean() < 142


def test_transparent_film(built_rig_file, tmp_path):
    out = tmp_path / "alpha"
    result = run_lucy(
        "render",
        str(built_rig_file),
        "--out",
        str(out),
        "--frames",
        "1:1",
        "--resolution",
        "96x54",
        "--transparent",
    )
    assert result.returncode == 0, result.stderr[-2000:]
    image = read_png(out / "lucy_0001.png")
    assert image.shape == (54, 96, 4)
    assert (_corners(image)[:, 3] == 0).all()
    assert (image[..., 3] > 0).sum() > 150  # Lucy covers part of the frame
    assert (image[..., 3] >= 128).sum() > 30


def test_render_defaults(bpy, lucy_ext, ext_module, empty_scene):
    render_setup = ext_module("addon.blender.render_setup")
    scene = empty_scene
    render_setup.setup_render(scene)
    render = scene.render
    assert render.engine == render_setup.eevee_engine_id()
    assert "EEVEE" in render.engine
    assert (render.resolution_x, render.resolution_y, render.fps) == (1920, 1080, 30)
    assert scene.view_settings.view_transform == "Standard"
    assert scene.view_settings.look == "None"
    assert render.dither_intensity == 0.0
    assert not render.film_transparent
    assert scene.camera is not None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--frames", "5:2"), "last frame comes before"),
        (("--resolution", "big"), "expected WxH"),
        (("--frames", "x"), "expected A:B"),
        (("--frames", "1:5:0"), "step must be 1"),
    ],
)
def test_render_rejects_bad_options(built_rig_file, tmp_path, args, message):
    result = run_lucy("render", str(built_rig_file), "--out", str(tmp_path), *args)
    assert result.returncode == 2
    assert message in result.stderr


def test_render_missing_file(tmp_path):
    result = run_lucy("render", str(tmp_path / "nope.blend"), "--out", str(tmp_path))
    assert result.returncode == 2 and "no such .blend file" in result.stderr


def _frame_of(bpy, scene, points):
    """(N, 2) points in the scene camera's picture: 0..1 across width and height."""
    from bpy_extras.object_utils import world_to_camera_view

    bpy.context.view_layer.update()
    return np.array([tuple(world_to_camera_view(scene, scene.camera, p))[:2] for p in points])


def _box_corners(bpy, objects):
    from mathutils import Vector

    depsgraph = bpy.context.evaluated_depsgraph_get()
    corners = []
    for obj in objects:
        evaluated = obj.evaluated_get(depsgraph)
        corners += [evaluated.matrix_world @ Vector(c) for c in evaluated.bound_box]
    return corners


def test_setup_render_frames_lucy_not_the_default_cube(bpy, ext_module, lucy_ext):
    """The factory startup file (cube, camera, light) plus Lucy: *Set Up Keying Render*
    frames her, and the 2 m cube at the origin does not widen the shot."""
    bpy.ops.wm.read_homefile(use_empty=False)
    scene = bpy.context.scene
    assert "Cube" in scene.objects
    cube = scene.objects["Cube"]
    cube.location = (3.0, 2.0, 0.0)  # a prop beside her, not around her
    cube.scale = (2.0, 2.0, 2.0)
    ext_module("rigs.build_lucy").build_lucy_rig(scene)
    assert bpy.ops.lucy.setup_render() == {"FINISHED"}
    lucy = [o for o in scene.objects if o.type == "MESH" and o.parent is not None]
    assert len(lucy) > 20
    picture = _frame_of(bpy, scene, _box_corners(bpy, lucy))
    assert picture.min() > 0.0 and picture.max() < 1.0  # all of her, inside the frame
    assert np.ptp(picture[:, 1]) > 0.75  # and filling the height (margin 1.15)
    cube_picture = _frame_of(bpy, scene, _box_corners(bpy, [cube]))
    assert ((cube_picture < 0) | (cube_picture > 1)).any()  # the cube was not framed


def test_setup_render_frames_a_bare_armature_by_its_bones(bpy, ext_module, empty_scene):
    """No meshes on the armature: its posed bones are the character."""
    scene = empty_scene
    ext_module("rigs.build_lucy").build_lucy_rig(scene)
    for obj in [o for o in scene.objects if o.type == "MESH"]:
        bpy.data.objects.remove(obj)
    bpy.ops.mesh.primitive_plane_add(size=20.0, location=(0.0, 0.0, -0.01))  # a floor
    render_setup = ext_module("addon.blender.render_setup")
    render_setup.setup_render(scene)
    arm = next(o for o in scene.objects if o.type == "ARMATURE")
    heads = [arm.matrix_world @ b.head for b in arm.pose.bones if b.bone.use_deform]
    picture = _frame_of(bpy, scene, heads)
    assert picture.min() > 0.0 and picture.max() < 1.0
    assert np.ptp(picture[:, 1]) > 0.6


def _mp4_boxes(data: bytes, start: int = 0, end: int | None = None):
    """(type, payload) of the ISO-BMFF boxes in ``data[start:end]``."""
    end = len(data) if end is None else end
    while start + 8 <= end:
        size = int.from_bytes(data[start : start + 4], "big")
        kind = data[start + 4 : start + 8].decode("latin-1")
        if size < 8:
            return
        yield kind, start + 8, start + size
        start += size


def _mp4_video_samples(data: bytes) -> tuple[int, int]:
    """(sample count, width) of the first video track: moov/trak/mdia/minf/stbl/stsz."""
    path = ("moov", "trak", "mdia", "minf", "stbl")
    begin, end = 0, len(data)
    for name in path:
        begin, end = next((b, e) for k, b, e in _mp4_boxes(data, begin, end) if k == name)
    boxes = {k: (b, e) for k, b, e in _mp4_boxes(data, begin, end)}
    stsz = boxes["stsz"][0]
    count = int.from_bytes(data[stsz + 8 : stsz + 12], "big")
    stsd = boxes["stsd"][0]
    assert data[stsd + 12 : stsd + 16] == b"avc1"  # H.264
    width = int.from_bytes(data[stsd + 8 + 32 : stsd + 8 + 34], "big")
    return count, width


def test_render_video_is_an_h264_mp4_of_the_frames(built_rig_file, tmp_path):
    """``lucy render --video``: Blender's own FFMPEG output, one video sample per frame."""
    video = tmp_path / "clip" / "lucy.mp4"
    result = run_lucy(
        "render",
        str(built_rig_file),
        "--video",
        str(video),
        "--frames",
        "1:9:2",
        "--resolution",
        "64x36",
        "--samples",
        "1",
    )
    assert result.returncode == 0, result.stderr[-2000:]
    data = video.read_bytes()
    assert data[4:8] == b"ftyp"
    assert _mp4_video_samples(data) == (5, 64)  # frames 1, 3, 5, 7, 9 at 64 px wide
    assert not list(tmp_path.glob("*.png"))  # no --out: the video only


def test_render_needs_out_or_video(built_rig_file):
    result = run_lucy("render", str(built_rig_file))
    assert result.returncode == 2 and "--out DIR, --video FILE.mp4" in result.stderr
