"""Mixamo characters (FBX from mixamo.com; bones ``mixamorig:Hips`` ...).

The ``mixamorig:`` namespace (also ``mixamorig1:`` ... for several characters in one
file) is dropped before matching. T-pose rest; Spine, Spine1, Spine2 up the back.
"""

from typing import Final

from . import RigNames, fingers, sided

_FINGERS = {
    "thumb": "{s}HandThumb{i}",
    "f_index": "{s}HandIndex{i}",
    "f_middle": "{s}HandMiddle{i}",
    "f_ring": "{s}HandRing{i}",
    "f_pinky": "{s}HandPinky{i}",
}
_LIMBS = {
    "shoulder": "{s}Shoulder",
    "upper_arm": "{s}Arm",
    "forearm": "{s}ForeArm",
    "hand": "{s}Hand",
    "thigh": "{s}UpLeg",
    "shin": "{s}Leg",
    "foot": "{s}Foot",
    "toe": "{s}ToeBase",
}

NAMES: Final = RigNames(
    kind="mixamo",
    description="Mixamo (mixamorig:)",
    source="Mixamo FBX skeleton naming",
    bones={
        "hips": ("Hips",),
        "spine": ("Spine",),
        "chest": ("Spine2", "Spine1"),
        "neck": ("Neck",),
        "head": ("Head",),
        **sided(_LIMBS, "Left", "Right"),
        **fingers(_FINGERS, "Left", "Right"),
    },
)
