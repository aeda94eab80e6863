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
