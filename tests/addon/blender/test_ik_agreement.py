"""The core's analytic two-bone IK agrees with the rig's Blender IK constraints (1 mm).

Same targets, same poles: each limb's IK control is moved to a target and its pole bone
to a pole derived from the core's own solution; Blender evaluates its IK constraints and
the elbow (knee) and wrist (ankle) it finds are compared with the core's.

The rig's pole angle keeps each limb in its rest pose with the pole at rest, so the
pole that reproduces a bend plane keeps the rest relation between the bend direction
and the pole direction (the angle ``delta`` about the limb axis, measured at rest).
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.blender

LIMBS = {  # tip bone of the IK chain -> (upper, lower, end role, IK control, pole bone)
    "forearm.L": ("upper_arm.L", "forearm.L", "hand.L", "hand_ik.L", "elbow_pole.L"),
    "forearm.R": ("upper_arm.R", "forearm.R", "hand.R", "hand_ik.R", "elbow_pole.R"),
    "shin.L": ("thigh.L", "shin.L", "foot.L", "foot_ik.L", "knee_pole.L"),
    "shin.R": ("thigh.R", "shin.R", "foot.R", "foot_ik.R", "knee_pole.R"),
}


def _perpendicular(v, axis):
    return v - np.dot(v, axis) * axis


def _signed_angle(a, b, axis):
    return float(np.arctan2(np.dot(np.cross(a, b), axis), np.dot(a, b)))


def _place(pose_bone, position):
    """Put a pose bone's head at ``position`` (armature space), keeping its rest rotation."""
    from mathutils import Matrix

    rest = pose_bone.bone.matrix_local.copy()
    rest.translation = position
    pose_bone.matrix = Matrix(rest)


def test_analytic_ik_agrees_with_blender_ik_within_1_mm(bpy, lucy_rig, ext_module):
    ik = ext_module("addon.core.ik")
    quat = ext_module("common.rotation_arrays")
    character = ext_module("addon.blender.character").character_from_armature(lucy_rig)
    bones = lucy_rig.pose.bones
    for pb in bones:
        if "ik_fk" in pb:
            pb["ik_fk"] = 1.0
    rng = np.random.default_rng(17)
    worst = 0.0
    checked = 0
    for _tip, (upper, lower, end, control, pole) in LIMBS.items():
        root = character.head(upper)
        rest_middle = character.head(lower)
        rest_end = character.head(end)
        l1 = float(np.linalg.norm(rest_middle - root))
        l2 = float(np.linalg.norm(rest_end - rest_middle))
        rest_axis = quat.unit(rest_end - root)
        rest_pole = np.array(lucy_rig.data.bones[pole].head_local)
        delta = _signed_angle(
            quat.unit(_perpendicular(rest_middle - root, rest_axis)),
            quat.unit(_perpendicular(rest_pole - root, rest_axis)),
            rest_axis,
        )
        arm = upper.startswith("upper_arm")
        for _trial in range(5):
            # A reachable target (10..95 % of full reach) in the limb's working range.
            direction = quat.unit(
                rng.normal(size=3) * [0.6, 0.6, 0.4] + ([0, -0.4, -0.6] if arm else [0, -0.3, -1])
            )
            distance = rng.uniform(0.1, 0.95) * (l1 + l2)
            distance = max(distance, abs(l1 - l2) + 0.02)
            target = root + direction * distance
            bend = rng.normal(size=3)
            ours = ik.two_bone_ik(root, target, l1, l2, bend, softness=0.0)
            axis = quat.unit(target - root)
            elbow_dir = quat.unit(_perpendicular(ours.middle - root, axis))
            pole_dir = quat.rotate(quat.from_axis_angle(axis, delta), elbow_dir)
            pole_point = ours.middle + pole_dir * 0.5
            for pb in bones:
                pb.matrix_basis.identity()
            bpy.context.view_layer.update()
            _place(bones[control], target)
            _place(bones[pole], pole_point)
            bpy.context.view_layer.update()
            blender_middle = np.array(bones[lower].head)
            blender_end = np.array(bones[lower].tail)
            error = max(
                np.linalg.norm(blender_middle - ours.middle),
                np.linalg.norm(blender_end - ours.end),
            )
            worst = max(worst, error)
            checked += 1
            assert error < 1e-3, (upper, target, error)
    assert checked == 20
    print(f"worst disagreement {worst * 1000:.3f} mm")
