"""The bone, control and landmark names Lucy's rig must have, as plain data.

No project import here: both the pure layout tests and the Blender-side rig tests use
these names, and the Blender side must reach the project only through the extension as
Blender loaded it (one import name per module, see tests/import_names.py).
"""

from __future__ import annotations

FINGERS = ("thumb", "f_index", "f_middle", "f_ring", "f_pinky")

DEFORM_BONES = (
    ["hips", "spine", "chest", "neck", "head", "jaw"]
    + [
        f"{base}.{side}"
        for side in "LR"
        for base in ("shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
    ]
    + [f"{finger}.{i:02d}.{side}" for side in "LR" for finger in FINGERS for i in (1, 2, 3)]
)
CONTROLS = ["root", "torso"] + [
    f"{base}.{side}" for side in "LR" for base in ("hand_ik", "foot_ik", "elbow_pole", "knee_pole")
]
LANDMARKS = ["LM-head_top", "LM-face", "LM-chin", "LM-chest"] + [
    f"LM-{base}.{side}" for side in "LR" for base in ("shoulder", "hip", "knee", "palm", "sole")
]
