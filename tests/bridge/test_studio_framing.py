"""The embedded emulated studio's camera frames Lucy: every landmark and joint of Lucy,
as the studio's performer moves her, projects inside the picture of the studio's
camera at every sample time, through the default lens calibration (pure numpy: the
same FreeD -> camera conversion the live session and the bake use, no render)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.lens import LensCalibration, freed_camera_orientation
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import Retargeter
from lucy_live.bridge import config
from lucy_live.bridge.camera_sim import open_camera
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.urls import UrlError, parse
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ..conftest import REPO

STUDIO = REPO / "bridge" / "studios" / "emulated.toml"
ASPECT = 16 / 9  # every render the project makes: 1920x1080, 960x540, 480x270
FILL = 0.95  # the outermost point stays inside 95 % of the half-width and half-height


def _studio_motions() -> tuple[str, str]:
    studio = config.load(STUDIO)
    by_name = {d.name: d for d in studio.devices}
    return by_name["flock"].emulate["motion"], by_name["camera"].emulate["motion"]


@pytest.fixture(scope="module")
def lucy_points() -> np.ndarray:
    """(P, 3) every landmark and bone head of Lucy over two cycles of the studio's motion,
    at 15 frames/s, as the retargeter poses her (metres, Blender axes)."""
    body_url, _ = _studio_motions()
    performer = open_performer(body_url)
    times = np.arange(0.0, 2 * performer.period_s, 1 / 15)
    profile = PerformerProfile.from_dict(performer.calibration())
    pose = Retargeter(profile, Character.from_layout(LUCY_LAYOUT)).solve(performer.sample(times))
    points = [pose.bone_heads().reshape(-1, 3)]
    points += list(pose.landmarks().values())
    return np.concatenate(points)


def project(points: np.ndarray, camera_url: str, times: np.ndarray) -> np.ndarray:
    """(T, P, 2) image coordinates of ``points`` through the camera of ``camera_url`` at
    ``times``: -1..1 across the frame width and height; inf behind the camera."""
    camera = open_camera(parse(camera_url, ""))
    s = camera.sample(times)
    lens = LensCalibration()
    orientation = freed_camera_orientation(s.pan, s.tilt, s.roll)
    location = lens.camera_location(s.position, orientation, s.zoom)
    focal = lens.focal_length_mm(s.zoom)
    half_width = lens.sensor_width_mm / 2
    # World -> camera axes (x right, y up, looking down -z), for every time and point.
    rotation = quat.to_matrix(orientation)  # (T, 3, 3), columns the camera's axes
    rel = points[None, :, :] - location[:, None, :]
    local = np.einsum("tji,tpj->tpi", rotation, rel)
    depth = -local[..., 2]
    safe = np.where(depth > 1e-6, depth, np.nan)
    x = focal[:, None] * local[..., 0] / safe / half_width
    y = focal[:, None] * local[..., 1] / safe / (half_width / ASPECT)
    image = np.stack((x, y), axis=-1)
    return np.where(np.isnan(image), np.inf, image)


def test_the_studio_camera_always_shows_all_of_lucy(lucy_points):
    _, camera_url = _studio_motions()
    worst = np.zeros(2)
    for start in range(0, 300, 30):  # five minutes of the operator, 4 samples/s
        times = np.arange(start, start + 30.0, 0.25)
        image = project(lucy_points, camera_url, times)
        worst = np.maximum(worst, np.abs(image).max(axis=(0, 1)))
    assert worst[0] < FILL and worst[1] < FILL, (
        f"Lucy reaches {worst[0]:.2f} of the half-width and {worst[1]:.2f} of the "
        f"half-height of the studio camera's frame (at most {FILL}): {camera_url}"
    )


def test_lucy_fills_a_good_part_of_the_frame(lucy_points):
    """Framed, not lost in the distance: at the widest zoom she is over half the height."""
    _, camera_url = _studio_motions()
    image = project(lucy_points, camera_url, np.arange(0.0, 60.0, 0.25))
    height = image[..., 1].max(axis=1) - image[..., 1].min(axis=1)
    assert height.min() > 1.0  # of 2.0, the whole frame height


def test_the_projection_sees_a_figure_leave_the_frame(lucy_points):
    """The old default camera (tilt -3 degrees, the whole 20x zoom) loses Lucy."""
    image = project(lucy_points, "sim://camera?seed=1", np.arange(0.0, 60.0, 0.25))
    assert np.abs(image).max() > 1.0


def test_camera_url_sets_centre_tilt_pan_swing_and_zoom_travel():
    times = np.arange(0.0, 120.0, 0.05)
    s = open_camera(parse("sim://camera?seed=3&tilt=-10&pan=5&zoom_min=2000&zoom_max=2100", ""))
    samples = s.sample(times)
    assert abs(samples.tilt.mean() + 10.0) < 0.3
    assert samples.tilt.min() >= -12.0 - 1e-9 and samples.tilt.max() <= -8.0 + 1e-9
    assert np.abs(samples.pan).max() <= 5.0 + 1e-9 and np.abs(samples.pan).max() > 3.0
    assert samples.zoom.min() == 2000 and samples.zoom.max() == 2100
    # Without the parameters: the old operator, swinging by the seed's own amplitudes.
    wide = open_camera(parse("sim://camera?seed=3", "")).sample(times)
    assert np.abs(wide.pan).max() > 5.0 and abs(wide.tilt.mean() + 3.0) < 0.3


@pytest.mark.parametrize("query", ["tilt=95", "pan=-1", "zoom_min=2000&zoom_max=1000", "tilt=down"])
def test_bad_camera_parameters_are_refused_with_the_form(query):
    with pytest.raises(UrlError, match="tilt=DEG"):
        open_camera(parse(f"sim://camera?{query}", ""))
