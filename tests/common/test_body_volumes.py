"""Body volumes: elliptic cylinders fitted to a part's mesh, the depth of points inside
and the push that takes a point out to the wall."""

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
    np.testing.assert_allclose(v.radii, (0.1, 0.05), atol=1e-9)
    assert v.length == pytest.approx(0.4)
    np.testing.assert_allclose(v.start, (0, 0, 0), atol=1e-9)
    with pytest.raises(ValueError, match=r"'hips'.*no length"):
        fit_body_volume("hips", mesh, (0, 0, 0.1), (0, 0, 0.1), (1, 0, 0))
    with pytest.raises(ValueError, match=r"'hips'.*X axis"):
        fit_body_volume("hips", mesh, (0, 0, 0.1), (0, 0, 0.2), (0, 0, 1))
