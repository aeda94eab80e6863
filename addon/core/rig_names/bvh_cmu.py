"""CMU motion captures as Blender's BVH importer builds them (File > Import > BVH).

The importer makes one bone per BVH joint, named after the joint, from the joint to its
child: so the bone named after a joint is the segment that *starts* there (in the
3ds Max conversion ``LeftShoulder`` is the upper arm, ``LeftHip`` the thigh). Three
conversions of the CMU database are common, all listed here:

- the MotionBuilder-friendly one (``Hips``, ``LowerBack``, ``Spine``, ``Spine1``,
  ``LeftArm``, ``LeftUpLeg`` ...);
- the 3ds Max one (``lowerback``, ``Chest``, ``LeftCollar``, ``LeftShoulder``,
  ``LeftElbow``, ``LeftWrist``, ``LeftHip``, ``LeftKnee``, ``LeftAnkle`` ...);
- the DAZ/Poser one (``hip``, ``abdomen``, ``chest``, ``lCollar``, ``lShldr``,
  ``lForeArm``, ``lThigh``, ``lShin``, ``lFoot`` ...).
"""

from typing import Final

from . import RigNames, sided

_MOTIONBUILDER = {
    "shoulder": "{s}Shoulder",
    "upper_arm": "{s}Arm",
    "forearm": "{s}ForeArm",
    "hand": "{s}Hand",
    "thigh": "{s}UpLeg",
    "shin": "{s}Leg",
    "foot": "{s}Foot",
    "toe": "{s}ToeBase",
}
_MAX = {
    "shoulder": "{s}Collar",
    "upper_arm": "{s}Shoulder",
    "forearm": "{s}Elbow",
    "hand": "{s}Wrist",
    "thigh": "{s}Hip",
    "shin": "{s}Knee",
    "foot": "{s}Ankle",
    "toe": "{s}Toe",
}
_DAZ = {
    "shoulder": "{s}Collar",
    "upper_arm": "{s}Shldr",
    "forearm": "{s}ForeArm",
    "hand": "{s}Hand",
    "thigh": "{s}Thigh",
    "shin": "{s}Shin",
    "foot": "{s}Foot",
    "thumb.01": "{s}Thumb1",
    "thumb.02": "{s}Thumb2",
    "f_index.01": "{s}Index1",
    "f_index.02": "{s}Index2",
    "f_middle.01": "{s}Mid1",
    "f_middle.02": "{s}Mid2",
    "f_ring.01": "{s}Ring1",
    "f_ring.02": "{s}Ring2",
    "f_pinky.01": "{s}Pinky1",
    "f_pinky.02": "{s}Pinky2",
}

MOTIONBUILDER: Final = RigNames(
    kind="bvh_cmu",
    description="CMU BVH (MotionBuilder-friendly conversion)",
    source="CMU Graphics Lab Motion Capture Database, BVH conversions",
    bones={
        "hips": ("Hips",),
        "spine": ("LowerBack",),
        "chest": ("Spine1", "Spine"),
        "neck": ("Neck",),
        "head": ("Head",),
        "thumb.01.L": ("LThumb",),
        "thumb.01.R": ("RThumb",),
        "f_index.01.L": ("LeftHandIndex1",),
        "f_index.01.R": ("RightHandIndex1",),
        **sided(_MOTIONBUILDER, "Left", "Right"),
    },
)
MAX: Final = RigNames(
    kind="bvh_cmu_max",
    description="CMU BVH (3ds Max conversion)",
    source="CMU Graphics Lab Motion Capture Database, BVH conversions",
    bones={
        "hips": ("Hips",),
        "spine": ("lowerback",),
        "chest": ("Chest2", "Chest"),
        "neck": ("lowerneck", "Neck"),
        "head": ("Head",),
        "thumb.01.L": ("LThumb",),
        "thumb.01.R": ("RThumb",),
        **sided(_MAX, "Left", "Right"),
    },
)
DAZ: Final = RigNames(
    kind="bvh_daz",
    description="CMU BVH (DAZ/Poser conversion)",
    source="CMU Graphics Lab Motion Capture Database, BVH conversions",
    bones={
        "hips": ("hip",),
        "spine": ("abdomen",),
        "chest": ("chest",),
        "neck": ("neck",),
        "head": ("head",),
        **sided(_DAZ, "l", "r"),
    },
)
