"""Lens tables and FreeD camera orientation."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.lens import (
    EncoderRange,
    LensCalibration,
    LensTable,
    LensTableError,
    freed_camera_orientation,
)
from lucy_live.common import rotation_arrays as quat


def test_encoder_normalisation_and_inversion():
    panasonic = EncoderRange(0x555, 0xFFF)
    assert panasonic.normalise([0x555, 0xFFF, 0x0]).tolist() == [0.0, 1.0, 0.0]
    assert EncoderRange(0, 100, inverted=True).normalise(25) == pytest.approx(0.75)
    with pytest.raises(LensTableError, match="empty"):
        EncoderRange(5, 5).normalise(5)


def test_table_interpolates_and_holds_the_ends():
    table = LensTable("zoom -> focal length (mm)", (0.0, 0.5, 1.0), (10.0, 20.0, 100.0))
    assert table([0.25, 0.75, -1.0, 2.0]).tolist() == [15.0, 60.0, 10.0, 100.0]
    assert LensTable.from_json(table.to_json()) == table


@pytest.mark.parametrize(
    ("inputs", "outputs", "message"),
    [
        ((0.0, 0.0), (1.0, 2.0), "row 1: input 0.0 does not increase"),
        ((0.0,), (1.0,), "at least 2 rows"),
        ((0.0, np.nan), (1.0, 2.0), "row 1: not a finite number"),
    ],
)
def test_bad_tables_are_refused_with_row_and_reason(inputs, outputs, message):
    with pytest.raises(LensTableError, match=message):
        LensTable("focus", inputs, outputs)


def test_bad_table_json_names_the_expected_form():
    with pytest.raises(LensTableError, match="expected"):
        LensTable.from_json({"rows": "nope"})


def test_default_calibration_is_a_broadcast_zoom():
    lens = LensCalibration()
    wide, tele = lens.focal_length_mm([0x555, 0xFFF])
    assert wide == pytest.approx(8.5) and tele == pytest.approx(170.0)
    near, far = lens.focus_distance_m([0x555, 0xFFF])
    assert near == pytest.approx(0.8) and far >= 500
    assert np.all(np.diff(lens.focal_length_mm(np.arange(0x555, 0x1000, 0x10))) > 0)


def test_calibration_round_trips_through_a_take_header():
    lens = LensCalibration(zoom_range=EncoderRange(0, 0x7AC0), sensor_width_mm=8.8)
    assert LensCalibration.from_header({"lens": lens.to_json()}) == lens
    assert LensCalibration.from_header({}) == LensCalibration()
    with pytest.raises(LensTableError, match="zoom_range"):
        LensCalibration.from_json('{"focus_range": {}}')


def _view_and_up(q):
    view = quat.rotate(q, np.array([0.0, 0.0, -1.0]))  # Blender cameras look down -Z
    up = quat.rotate(q, np.array([0.0, 1.0, 0.0]))
    return view, up


@pytest.mark.parametrize(
    ("pan", "tilt", "roll", "view", "up"),
    [
        (0, 0, 0, (0, 1, 0), (0, 0, 1)),
        (90, 0, 0, (1, 0, 0), (0, 0, 1)),  # clockwise from above: +Y turns to +X
        (0, 30, 0, (0, np.cos(np.radians(30)), np.sin(np.radians(30))), None),
        (0, 0, 90, (0, 1, 0), (1, 0, 0)),
    ],  # clockwise from behind: up leans to the right
)
def test_freed_axes(pan, tilt, roll, view, up):
    q = freed_camera_orientation([pan], [tilt], [roll])[0]
    got_view, got_up = _view_and_up(q)
    assert np.allclose(got_view, view, atol=1e-9)
    if up is not None:
        assert np.allclose(got_up, up, atol=1e-9)


def test_mount_offset_and_nodal_shift_move_the_camera_along_its_own_axes():
    from lucy_live.addon.core.lens import (
        PANASONIC_RANGE,
        LensCalibration,
        LensTable,
        freed_camera_orientation,
    )

    lens = LensCalibration(
        mount_offset_m=(0.0, 0.1, 0.05),
        nodal_shift=LensTable("zoom -> entrance pupil shift (m)", (0.0, 1.0), (0.0, 0.2)),
    )
    # Panned 90 degrees clockwise the camera looks along +X; its up stays +Z.
    q = freed_camera_orientation([90.0, 90.0], [0.0, 0.0], [0.0, 0.0])
    pivot = np.array([[1.0, 2.0, 1.5], [1.0, 2.0, 1.5]])
    wide, tele = PANASONIC_RANGE.minimum, PANASONIC_RANGE.maximum
    got = lens.camera_location(pivot, q, np.array([wide, tele]))
    # wide: 0.1 up, 0.05 back (-X); tele: the pupil 0.2 m further forward (+X)
    np.testing.assert_allclose(got[0], [0.95, 2.0, 1.6], atol=1e-12)
    np.testing.assert_allclose(got[1], [1.15, 2.0, 1.6], atol=1e-12)
    back = LensCalibration.from_json(lens.to_json())
    assert back == lens
    assert LensCalibration().camera_location(pivot, q, [wide, tele]).tolist() == pivot.tolist()


def test_one_frame_camera_equals_the_array_path():
    from lucy_live.addon.core.lens import LensCalibration, LensTable, freed_camera_orientation

    rng = np.random.default_rng(3)
    lens = LensCalibration(
        mount_offset_m=(0.02, 0.1, 0.04),
        nodal_shift=LensTable("zoom -> entrance pupil shift (m)", (0.0, 1.0), (0.0, 0.15)),
    )
    for _ in range(50):
        pan, tilt, roll = rng.uniform(-180, 180), rng.uniform(-60, 60), rng.uniform(-5, 5)
        position = tuple(rng.uniform(-5, 5, 3))
        zoom, focus = rng.uniform(1000, 4400, 2)
        location, rotation, focal, distance = lens.camera_one(
            pan, tilt, roll, position, zoom, focus
        )
        q = freed_camera_orientation([pan], [tilt], [roll])
        np.testing.assert_allclose(rotation, q[0], atol=1e-12)
        expected = lens.camera_location(np.array([position]), q, [zoom])[0]
        np.testing.assert_allclose(location, expected, atol=1e-12)
        assert abs(focal - lens.focal_length_mm(zoom)) < 1e-9
        assert abs(distance - lens.focus_distance_m(focus)) < 1e-9
