"""Body volumes: elliptic cylinders with a profile, fitted to a part's mesh, the depth
of points inside and the push that takes a point out to the wall."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.common.body_volumes import BodyVolume, fit_body_volume


def _volume() -> BodyVolume:
    """Along +Z from the origin, 0.4 m long, semi-axes 0.10 (X) and 0.05 (Y)."""
    return BodyVolume(
        "chest",
        np.zeros(3),
        np.array([0.0, 0.0, 1.0]),
        0.4,
        np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        np.array([0.10, 0.05]),
    )


def test_depth_is_the_distance_to_the_wall_or_the_nearer_end():
    v = _volume()
    points = np.array(
        [
            [0.0, 0.0, 0.2],  # the axis: the smaller semi-axis deep
            [0.05, 0.0, 0.2],  # half-way to the wide wall
            [0.0, 0.04, 0.2],  # 1 cm from the narrow wall
            [0.0, 0.0, 0.01],  # 1 cm from the start
            [0.2, 0.0, 0.2],  # outside
            [0.0, 0.0, 0.5],  # past the end
        ]
    )
    np.testing.assert_allclose(v.depth(points), [0.05, 0.05, 0.01, 0.01, 0.0, 0.0], atol=1e-12)


def test_a_point_inside_goes_out_to_the_wall_along_its_radial_line_and_no_further():
    v = _volume()
    inside = np.array([[0.03, 0.02, 0.1], [-0.01, -0.03, 0.3]])
    out = v.push_out(inside)
    assert np.all(v.depth(out) < 1e-12)
    np.testing.assert_allclose(out[:, 2], inside[:, 2])  # never along the axis
    for p, q in zip(inside, out, strict=True):
        # Same direction from the axis, on the ellipse.
        assert p[0] * q[1] - p[1] * q[0] == pytest.approx(0.0, abs=1e-12)
        assert (q[0] / 0.10) ** 2 + (q[1] / 0.05) ** 2 == pytest.approx(1.0)
    outside = np.array([[0.2, 0.0, 0.2], [0.0, 0.0, -0.1], [0.0, 0.0, 0.45]])
    np.testing.assert_array_equal(v.push_out(outside), outside)
    on_axis = v.push_out(np.array([0.0, 0.0, 0.2]))
    np.testing.assert_allclose(on_axis, [0.10, 0.0, 0.2])


def test_a_fit_spans_the_mesh_and_names_the_bone_it_cannot_fit():
    angles = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    ring = np.stack((0.1 * np.cos(angles), 0.05 * np.sin(angles)), 1)
    mesh = np.array([[*p, z] for z in np.linspace(0.0, 0.4, 11) for p in ring])
    v = fit_body_volume("hips", mesh, (0, 0, 0.1), (0, 0, 0.2), (1, 0, 0), percentile=100.0)
    np.testing.assert_allclose(v.radii, np.broadcast_to((0.1, 0.05), v.radii.shape), atol=1e-9)
    assert v.length == pytest.approx(0.4)
    np.testing.assert_allclose(v.start, (0, 0, 0), atol=1e-9)
    with pytest.raises(ValueError, match=r"'hips'.*no length"):
        fit_body_volume("hips", mesh, (0, 0, 0.1), (0, 0, 0.1), (1, 0, 0))
    with pytest.raises(ValueError, match=r"'hips'.*X axis"):
        fit_body_volume("hips", mesh, (0, 0, 0.1), (0, 0, 0.2), (0, 0, 1))


def _flared_mesh(bottom: float, top: float, length: float = 0.12) -> np.ndarray:
    """A bowl-like part along +Z: rings whose semi-axes grow linearly from ``bottom`` to
    ``top`` (X; Y is half of X), 24 rings of 16 vertices."""
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    rows = []
    for z in np.linspace(0.0, length, 24):
        r = bottom + (top - bottom) * z / length
        rows += [[r * np.cos(t), 0.5 * r * np.sin(t), z] for t in angles]
    return np.array(rows)


def test_a_fitted_profile_follows_a_part_that_flares():
    """A pelvis-like part reaching 5 cm out at its floor and 11 cm at its crest: the
    fitted wall follows it, so a point 6 cm out near the floor is outside and one 6 cm
    out near the crest is 3 cm deep (and is pushed out there)."""
    mesh = _flared_mesh(0.05, 0.11)
    v = fit_body_volume("hips", mesh, (0, 0, 0.0), (0, 0, 0.1), (1, 0, 0), percentile=100.0)
    assert len(v.stations) == 8
    assert np.all(np.diff(v.radii[:, 0]) > 0)  # wider up the part
    low, high = np.array([0.06, 0.0, 0.01]), np.array([0.06, 0.0, 0.08])
    assert v.depth(low) == 0.0
    assert v.depth(high) > 0.025  # the wall is 9 cm out there
    np.testing.assert_array_equal(v.push_out(low), low)
    out = v.push_out(high)
    assert v.depth(out) < 1e-12 and out[0] > 0.085
    # Every slice's vertices lie on or within the wall at their station (100th percentile).
    along = (mesh - v.start) @ v.axis
    across = (mesh - v.start) @ v.basis[0]
    assert np.all(np.abs(across) <= v.semi_axes(along)[:, 0] + 0.004)


def test_a_low_poly_part_is_one_cylinder_and_bad_profiles_are_refused():
    box = np.array([[x, y, z] for x in (-0.15, 0.15) for y in (-0.1, 0.1) for z in (0, 0.15)])
    v = fit_body_volume("hips", box, (0, 0, 0), (0, 0, 0.1), (1, 0, 0), percentile=100.0)
    assert v.stations.shape == (1,) and v.radii.shape == (1, 2)
    np.testing.assert_allclose(v.semi_axes([-1.0, 0.05, 1.0]), [[0.15, 0.1]] * 3)
    basis = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    axis = np.array([0.0, 0, 1])
    with pytest.raises(ValueError, match=r"'chest'.*radii \(2, 2\).*3 station"):
        BodyVolume("chest", np.zeros(3), axis, 0.4, basis, np.ones((2, 2)), np.arange(3.0))
    with pytest.raises(ValueError, match=r"'chest'.*stations must increase"):
        BodyVolume("chest", np.zeros(3), axis, 0.4, basis, np.ones((2, 2)), np.zeros(2))
