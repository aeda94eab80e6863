"""Unreal Engine mannequin (UE4 ``SK_Mannequin``; UE5 Manny and Quinn).

UE4 has ``spine_01`` to ``spine_03`` and one neck bone; UE5 has ``spine_01`` to
``spine_05`` and ``neck_01``, ``neck_02``. Side suffixes ``_l`` / ``_r``; twist bones
(``upperarm_twist_01_l``) are left to follow their parents.
"""

from typing import Final

from . import RigNames, fingers, sided

_LIMBS = {
    "shoulder": "clavicle_{s}",
    "upper_arm": "upperarm_{s}",
    "forearm": "lowerarm_{s}",
    "hand": "hand_{s}",
    "thigh": "thigh_{s}",
    "shin": "calf_{s}",
    "foot": "foot_{s}",
    "toe": "ball_{s}",
}
_FINGERS = {
    "thumb": "thumb_0{i}_{s}",
    "f_index": "index_0{i}_{s}",
    "f_middle": "middle_0{i}_{s}",
    "f_ring": "ring_0{i}_{s}",
    "f_pinky": "pinky_0{i}_{s}",
}

NAMES: Final = RigNames(
    kind="unreal",
    description="Unreal Engine mannequin (UE4/UE5)",
    source="Epic Games mannequin skeleton naming",
    bones={
        "hips": ("pelvis",),
        "spine": ("spine_01",),
        "chest": ("spine_05", "spine_03"),
        "neck": ("neck_01",),
        "head": ("head",),
        **sided(_LIMBS, "l", "r"),
        **fingers(_FINGERS, "l", "r"),
    },
)
