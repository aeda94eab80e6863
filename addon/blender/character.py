"""Read a character description for the core out of any armature (Blender adapter).

The core works on plain arrays (:class:`..core.character.Character`); this gathers them
from an armature object in the rest pose, whatever its current pose: bone heads, tails
and rest orientations (``Bone.matrix_local``, armature space, metres) in parent-first
order, and the landmark empties (``LM-*``) parented to its bones.
"""

from __future__ import annotations

import bpy
from mathutils import Matrix

from ..core.character import Character

LANDMARK_PREFIX = "LM-"


def _parent_first(bones) -> list:
    ordered, seen = [], set()

    def visit(bone) -> None:
        if bone.name in seen:
            return
        if bone.parent is not None:
            visit(bone.parent)
        seen.add(bone.name)
        ordered.append(bone)

    for bone in bones:
        visit(bone)
    return ordered


def landmark_rest_positions(arm_obj: bpy.types.Object) -> list[tuple[str, str, tuple]]:
    """(name, bone, armature-space rest position) of every ``LM-*`` empty on ``arm_obj``."""
    out = []
    for obj in sorted(arm_obj.children, key=lambda o: o.name):
        if not obj.name.startswith(LANDMARK_PREFIX) or obj.parent_type != "BONE":
            continue
        bone = arm_obj.data.bones.get(obj.parent_bone)
        if bone is None:
            continue
        # A child of a bone hangs from the bone's tail: rest tail matrix, then the child's
        # parent inverse and its own transform (independent of the current pose).
        tail = bone.matrix_local @ Matrix.Translation((0.0, bone.length, 0.0))
        rest = tail @ obj.matrix_parent_inverse @ obj.matrix_basis
        out.append((obj.name, bone.name, tuple(rest.translation)))
    return out


def character_from_armature(
    arm_obj: bpy.types.Object, bone_map: dict[str, str] | None = None
) -> Character:
    """The core's character description of ``arm_obj`` (rest pose, armature space).

    ``bone_map`` maps the core's role names (``upper_arm.L`` ...) to this rig's bone
    names where they differ; Lucy's own rig needs none. Raises
    ``core.character.CharacterError`` naming a missing role or landmark.
    """
    bones = []
    rest_orientations = {}
    for bone in _parent_first(arm_obj.data.bones):
        matrix = bone.matrix_local
        bones.append(
            (
                bone.name,
                tuple(bone.head_local),
                tuple(bone.tail_local),
                bone.parent.name if bone.parent else None,
                tuple(matrix.col[2][:3]),
            )
        )
        rest_orientations[bone.name] = tuple(matrix.to_quaternion())
    return Character.from_bones(
        bones,
        landmark_rest_positions(arm_obj),
        bone_map=bone_map,
        rest_orientations=rest_orientations,
    )
