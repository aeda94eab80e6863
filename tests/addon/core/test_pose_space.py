"""Armature-space transforms to pose-bone channels and back."""

from __future__ import annotations

import itertools

import numpy as np

from lucy_live.addon.core.pose_space import (
    QuaternionContinuity,
    armature_pose,
    continuous_quaternions,
    local_basis,
    matrices_from,
)
from lucy_live.common import rotation_arrays as quat

RNG = np.random.default_rng(7)


def _random_rest(bones: int) -> np.ndarray:
    return matrices_from(quat.normalise(RNG.normal(size=(bones, 4))), RNG.normal(size=(bones, 3)))


def test_local_basis_inverts_armature_pose():
    parents = [-1, 0, 1, 1, 0]
    rest = _random_rest(len(parents))
    rotation = quat.normalise(RNG.normal(size=(20, len(parents), 4)))
    location = RNG.normal(size=(20, len(parents), 3)) * 0.1
    pose = armature_pose(rotation, location, rest, parents)
    got_rotation, got_location = local_basis(pose, rest, parents)
    assert np.allclose(np.abs(np.sum(got_rotation * rotation, axis=-1)), 1.0, atol=1e-9)
    assert np.allclose(got_location, location, atol=1e-9)


def test_rest_pose_is_identity_basis():
    parents = [-1, 0, 1]
    rest = _random_rest(3)
    pose = np.broadcast_to(rest, (4, 3, 4, 4))
    rotation, location = local_basis(pose, rest, parents)
    assert np.allclose(np.abs(rotation[..., 0]), 1.0) and np.allclose(location, 0.0)


def test_quaternion_signs_are_made_continuous():
    q = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.linspace(0, 6 * np.pi, 200))
    flipped = q * np.where(RNG.random(200) < 0.5, -1.0, 1.0)[:, None]
    smooth = continuous_quaternions(flipped)
    assert (np.sum(smooth[1:] * smooth[:-1], axis=-1) > 0).all()
    assert np.allclose(np.abs(np.sum(smooth * q, axis=-1)), 1.0)


def test_long_takes_are_converted_in_chunks_without_seams():
    parents = [-1, 0, 1, 2]
    rest = _random_rest(len(parents))
    frames = 2500  # more than two chunks
    angle = np.linspace(0, 4 * np.pi, frames)[:, None]
    axis = np.array([[0.3, 0.5, 0.8]] * len(parents)) / np.linalg.norm([0.3, 0.5, 0.8])
    rotation = quat.from_axis_angle(axis[None], angle * np.arange(1, 5)[None])
    location = np.zeros((frames, len(parents), 3))
    pose = armature_pose(rotation, location, rest, parents)
    got, _ = local_basis(pose, rest, parents)
    assert np.allclose(np.abs(np.sum(got * rotation, axis=-1)), 1.0, atol=1e-9)
    assert (np.sum(got[1:] * got[:-1], axis=-1) > 0).all()  # continuous across chunk seams


def test_quaternion_continuity_over_blocks_is_the_whole_streams():
    rng = np.random.default_rng(4)
    q = rng.normal(size=(300, 5, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    whole = continuous_quaternions(q)
    continuity = QuaternionContinuity()
    bounds = [0, 1, 2, 50, 51, 300]
    blocks = [continuity(q[a:b]) for a, b in itertools.pairwise(bounds)]
    assert np.array_equal(np.concatenate(blocks), whole)
    assert not np.array_equal(whole, q)  # signs were flipped
