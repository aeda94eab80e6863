"""Read rig geometry for the core and write pose arrays into pose bones, in bulk.

One ``foreach_get``/``foreach_set`` per channel for the whole armature: the live path
writes a solved frame this way, and the bake reads rest matrices from here. Pose bones
written with ``foreach_set`` do not tag the depsgraph, so the object is tagged here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import bpy
import numpy as np


@dataclass(frozen=True)
class RigArrays:
    """Rest geometry of an armature as arrays, in pose-bone order.

    ``names`` (B,), ``rest`` (B, 4, 4) ``Bone.matrix_local`` (armature space, metres),
    ``parents`` (B,) index of each bone's parent or -1.
    """

    names: tuple[str, ...]
    rest: np.ndarray
    parents: tuple[int, ...]
    armature_location: tuple[str, ...] = ()
    """Bones whose location channel is in armature axes (``Bone.use_local_location``
    off, as on Rigify's IK controls)."""

    def index(self, name: str) -> int:
        return self.names.index(name)


def rig_arrays(arm_obj: bpy.types.Object) -> RigArrays:
    """Rest matrices and parent indices of every bone, in ``arm_obj.pose.bones`` order."""
    bones = arm_obj.data.bones
    names = tuple(pb.name for pb in arm_obj.pose.bones)
    index = {name: i for i, name in enumerate(names)}
    rest = np.empty(len(names) * 16, dtype=np.float32)
    # Bone.matrix_local is read row by row with foreach_get: transpose to get rows.
    bones.foreach_get("matrix_local", rest)
    rest = rest.reshape(len(names), 4, 4).transpose(0, 2, 1).astype(float)
    order = [bones.find(name) for name in names]
    rest = rest[order]
    parents = tuple(index[bones[n].parent.name] if bones[n].parent else -1 for n in names)
    armature_location = tuple(n for n in names if not bones[n].use_local_location)
    return RigArrays(names, rest, parents, armature_location)


def _read(arm_obj: bpy.types.Object, attribute: str, width: int) -> np.ndarray:
    values = np.empty(len(arm_obj.pose.bones) * width, dtype=np.float32)
    arm_obj.pose.bones.foreach_get(attribute, values)
    return values.reshape(-1, width)


def apply_pose(
    arm_obj: bpy.types.Object,
    bone_indices: Sequence[int],
    rotation: np.ndarray | None = None,
    location: np.ndarray | None = None,
) -> None:
    """Write one frame: quaternions (K, 4) (w, x, y, z) and/or locations (K, 3) into the
    pose bones at ``bone_indices`` (pose-bone order), leaving the others as they are."""
    bones = arm_obj.pose.bones
    indices = np.asarray(bone_indices, dtype=int)
    if rotation is not None:
        values = _read(arm_obj, "rotation_quaternion", 4)
        values[indices] = rotation
        bones.foreach_set("rotation_quaternion", values.ravel())
    if location is not None:
        values = _read(arm_obj, "location", 3)
        values[indices] = location
        bones.foreach_set("location", values.ravel())
    arm_obj.update_tag()  # foreach_set does not tag the depsgraph by itself


def armature_matrices(arm_obj: bpy.types.Object) -> np.ndarray:
    """The evaluated pose: (B, 4, 4) armature-space matrices of every pose bone."""
    values = np.empty(len(arm_obj.pose.bones) * 16, dtype=np.float32)
    arm_obj.pose.bones.foreach_get("matrix", values)
    return values.reshape(-1, 4, 4).transpose(0, 2, 1).astype(float)
