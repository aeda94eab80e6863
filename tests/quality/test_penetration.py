"""Self-penetration (issue 23): how deep a hand or forearm goes inside the character's
own body, from elliptic cylinders fitted to the body parts' rest meshes."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.solver.pose import CharacterPose
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body_volumes import fit_body_volume
from lucy_live.quality import metrics
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def _cylinder_mesh(centre, radii, length, rings=9, sides=24):
    """Vertices of an elliptic cylinder along Z: semi-axes ``radii`` along X and Y."""
    angles = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    z = np.linspace(-length / 2, length / 2, rings)
    ring = np.stack((radii[0] * np.cos(angles), radii[1] * np.sin(angles)), axis=1)
    return np.array([[*p, h] for h in z for p in ring]) + centre


def _pose(lucy, rotation=(1.0, 0.0, 0.0, 0.0)):
    """Every bone turned by ``rotation`` about the hips (the whole body turned)."""
    b = len(lucy.bone_names)
    rotations = np.tile(np.asarray(rotation, float), (1, b, 1))
    hips = lucy.rest_heads[lucy.roles["hips"]][None]
    zero = np.zeros((1, 4, 3))
    return CharacterPose(lucy, rotations, hips, zero, zero, np.zeros((1, 2), bool))


def test_a_volume_spans_its_mesh_along_the_bone_with_its_two_semi_axes():
    mesh = _cylinder_mesh(np.array([0.0, 0.0, 1.0]), (0.10, 0.05), 0.40)
    volume = fit_body_volume("chest", mesh, (0, 0, 0.9), (0, 0, 1.1), (1, 0, 0), percentile=100.0)
    np.testing.assert_allclose(
        volume.radii, np.broadcast_to((0.10, 0.05), volume.radii.shape), atol=1e-9
    )
    assert volume.length == pytest.approx(0.40)
    np.testing.assert_allclose(volume.start, (0.0, 0.0, 0.8), atol=1e-9)
    with pytest.raises(ValueError, match=r"'chest'.*no vertices"):
        fit_body_volume("chest", np.zeros((0, 3)), (0, 0, 0), (0, 0, 1), (1, 0, 0))


def test_a_wrist_inside_a_volume_is_as_deep_as_the_wall_and_moves_with_the_body(lucy):
    wrist = lucy.head("hand.L")
    radius = 0.03
    mesh = _cylinder_mesh(wrist, (radius, radius), 0.5)
    chest = lucy.bone_names[lucy.roles["chest"]]
    x_axis = quat.rotate(lucy.rest_orientations[lucy.roles["chest"]], np.array([1.0, 0, 0]))
    top = wrist + np.array([0.0, 0.0, 0.1])
    volume = fit_body_volume(chest, mesh, wrist, top, x_axis, percentile=100.0)
    at_rest = metrics.penetration_depths(_pose(lucy), [volume])
    # The wrist sits on the axis: the wall is the radius away (the forearm's samples nearer
    # the elbow are farther from the axis, the ends farther still).
    assert at_rest[0] == pytest.approx(radius, abs=1e-3)
    turned = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), 1.2)
    moved = metrics.penetration_depths(_pose(lucy, turned), [volume])
    assert moved[0] == pytest.approx(at_rest[0], abs=1e-9)


def test_a_volume_far_from_the_hands_reads_zero(lucy):
    far = _cylinder_mesh(np.array([2.0, 2.0, 0.5]), (0.05, 0.05), 0.2)
    name = lucy.bone_names[lucy.roles["hips"]]
    volume = fit_body_volume(name, far, (2, 2, 0.4), (2, 2, 0.6), (1, 0, 0))
    assert metrics.penetration_depths(_pose(lucy), [volume])[0] == 0.0
