"""VRM humanoid (VRM 1.0 humanoid bone names, and VRoid Studio's ``J_Bip_`` bones).

A VRM file names its humanoid bones in its own metadata (read by
:mod:`..vrm_humanoid` where it is kept); exporters and the VRM-Addon-for-Blender often
name the bones after them (``leftUpperArm``; VRM 0.x and 1.0 count the thumb
differently), and VRoid Studio models use ``J_Bip_L_UpperArm`` (``J_Bip_L_Thumb1`` ..
``Thumb3``, ``J_Bip_L_Little1``; its eyes ``J_Adj_L_FaceEye`` have no role). Both are
listed. The arms hang from
``upperChest`` where there is one.
"""

from typing import Final

from . import RigNames, fingers

_HUMANOID_LIMBS = {
    "shoulder": ("{s}Shoulder", "J_Bip_{s}_Shoulder"),
    "upper_arm": ("{s}UpperArm", "J_Bip_{s}_UpperArm"),
    "forearm": ("{s}LowerArm", "J_Bip_{s}_LowerArm"),
    "hand": ("{s}Hand", "J_Bip_{s}_Hand"),
    "thigh": ("{s}UpperLeg", "J_Bip_{s}_UpperLeg"),
    "shin": ("{s}LowerLeg", "J_Bip_{s}_LowerLeg"),
    "foot": ("{s}Foot", "J_Bip_{s}_Foot"),
    "toe": ("{s}Toes", "J_Bip_{s}_ToeBase"),
}
# VRM 1.0 counts the thumb Metacarpal, Proximal, Distal; VRM 0.x Proximal, Intermediate,
# Distal (the same three bones): each joint lists both, the 1.0 name first, and a name
# taken by an earlier joint is skipped, so either version's rig maps right.
_HUMANOID_FINGERS = {
    "thumb": (
        ("{s}ThumbMetacarpal", "{s}ThumbProximal"),
        ("{s}ThumbIntermediate", "{s}ThumbProximal"),
        ("{s}ThumbDistal",),
    ),
    "f_index": ("{s}IndexProximal", "{s}IndexIntermediate", "{s}IndexDistal"),
    "f_middle": ("{s}MiddleProximal", "{s}MiddleIntermediate", "{s}MiddleDistal"),
    "f_ring": ("{s}RingProximal", "{s}RingIntermediate", "{s}RingDistal"),
    "f_pinky": ("{s}LittleProximal", "{s}LittleIntermediate", "{s}LittleDistal"),
}
_VROID_FINGERS = {
    "thumb": "J_Bip_{s}_Thumb{i}",
    "f_index": "J_Bip_{s}_Index{i}",
    "f_middle": "J_Bip_{s}_Middle{i}",
    "f_ring": "J_Bip_{s}_Ring{i}",
    "f_pinky": "J_Bip_{s}_Little{i}",
}


def _humanoid_sided() -> dict[str, tuple[str, ...]]:
    # VRM humanoid names spell the side "left"/"right", VRoid "L"/"R": two templates.
    out: dict[str, tuple[str, ...]] = {}
    for role, (humanoid, vroid) in _HUMANOID_LIMBS.items():
        for side, word in (("L", "left"), ("R", "right")):
            out[f"{role}.{side}"] = (humanoid.format(s=word), vroid.format(s=side))
    for finger, joints in _HUMANOID_FINGERS.items():
        for k, templates in enumerate(joints):
            templates = (templates,) if isinstance(templates, str) else templates
            for side, word in (("L", "left"), ("R", "right")):
                out[f"{finger}.{k + 1:02d}.{side}"] = tuple(t.format(s=word) for t in templates)
    for role, names in fingers(_VROID_FINGERS, "L", "R").items():
        out[role] = out[role] + names
    return out


NAMES: Final = RigNames(
    kind="vrm",
    description="VRM humanoid / VRoid (J_Bip_)",
    source="VRM 1.0 humanoid specification; VRoid Studio bone naming",
    bones={
        "hips": ("hips", "J_Bip_C_Hips"),
        "spine": ("spine", "J_Bip_C_Spine"),
        "chest": ("upperChest", "chest", "J_Bip_C_UpperChest", "J_Bip_C_Chest"),
        "neck": ("neck", "J_Bip_C_Neck"),
        "head": ("head", "J_Bip_C_Head"),
        "jaw": ("jaw",),
        **_humanoid_sided(),
    },
)
