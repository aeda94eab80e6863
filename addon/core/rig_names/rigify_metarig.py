"""Rigify's human metarig (Add > Armature > Human (Meta-Rig), Blender's Rigify add-on).

The torso is one chain ``spine`` (the pelvis) to ``spine.006`` (the head); the arms hang
from ``spine.003``; limbs, hands and feet use Lucy's own names.
"""

from typing import Final

from . import FINGERS, RigNames, sided

_CENTRE = {
    "hips": ("spine",),
    "spine": ("spine.001",),
    "chest": ("spine.003", "spine.002"),
    "neck": ("spine.004",),
    "head": ("spine.006", "spine.005"),
    "jaw": ("jaw",),
}
_LIMBS = {
    name: f"{name}.{{s}}"
    for name in ("shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
}
_FINGERS = {f"{finger}.{i:02d}": f"{finger}.{i:02d}.{{s}}" for finger in FINGERS for i in (1, 2, 3)}

NAMES: Final = RigNames(
    kind="rigify_metarig",
    description="Rigify human metarig",
    source="Blender's Rigify add-on, metarigs/human.py",
    bones={**_CENTRE, **sided(_LIMBS, "L", "R"), **sided(_FINGERS, "L", "R")},
)
