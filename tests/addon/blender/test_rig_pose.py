"""Bulk pose I/O against Blender's own evaluation of the Lucy rig."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender


def test_rest_arrays_match_blender(bpy, lucy_rig, ext_module):
    rig_pose = ext_module("addon.blender.rig_pose")
    arrays = rig_pose.rig_arrays(lucy_rig)
    assert arrays.names == tuple(pb.name for pb in lucy_rig.pose.bones)
    for i, name in enumerate(arrays.names):
        bone = lucy_rig.data.bones[name]
        assert np.allclose(arrays.rest[i], np.array(bone.matrix_local), atol=1e-6), name
        parent = arrays.parents[i]
        assert (arrays.names[parent] if parent >= 0 else None) == (
            bone.parent.name if bone.parent else None
        )


def test_apply_pose_matches_core_forward_kinematics(bpy, lucy_rig, ext_module):
    rig_pose = ext_module("addon.blender.rig_pose")
    pose_space = ext_module("addon.core.pose_space")
    quat = ext_module("common.rotation_arrays")
    for pb in lucy_rig.pose.bones:
        if "ik_fk" in pb:
            pb["ik_fk"] = 0.0  # FK: the channels alone decide the pose
    arrays = rig_pose.rig_arrays(lucy_rig)
    rng = np.random.default_rng(11)
    count = len(arrays.names)
    rotation = quat.normalise(np.array([1.0, 0, 0, 0]) + rng.normal(scale=0.3, size=(count, 4)))
    location = np.zeros((count, 3))
    location[arrays.index("root")] = (0.1, -0.2, 0.0)
    rig_pose.apply_pose(lucy_rig, range(count), rotation, location)
    bpy.context.view_layer.update()
    evaluated = rig_pose.armature_matrices(lucy_rig)
    expected = pose_space.armature_pose(
        rotation[None], location[None], arrays.rest, arrays.parents
    )[0]
    assert np.abs(evaluated - expected).max() < 1e-5
    # and back: the channels recovered from Blender's evaluated matrices are the ones set
    got_rotation, got_location = pose_space.local_basis(
        evaluated[None], arrays.rest, arrays.parents
    )
    assert np.allclose(np.abs(np.sum(got_rotation[0] * rotation, axis=-1)), 1.0, atol=1e-5)
    assert np.allclose(got_location[0], location, atol=1e-5)
