"""Procedural humanoid skeletons named as other tools name them (numpy; only
:func:`build_armature` needs the ``bpy`` its caller passes in).

Mixamo, the Unreal mannequin, VRoid/VRM and a skeleton with meaningless names, in a
T-pose or an A-pose, optionally stored the way an FBX import stores them (centimetres,
Y up, the object turned 90 degrees about X and scaled 0.01). The pure tests detect their
bone maps; the Blender tests build them as armatures and bake onto them. Every skeleton
has extra bones the core has no role for (a second spine bone, twist bones, a head-top
end bone, Unreal's root) and rolls unlike Lucy's, so nothing works by accident.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

FINGERS = ("thumb", "f_index", "f_middle", "f_ring", "f_pinky")

# Generic joints: key -> (head, tail, parent key); left side only, the right mirrored.
_HEIGHT = 1.75


def _arm_directions(pose: str) -> tuple[np.ndarray, np.ndarray]:
    """Left upper arm and forearm directions: T-pose out along +X, A-pose 40 degrees
    down; elbows a little bent backwards (+Y) so the rest bend plane is defined."""
    drop = np.radians(0.0 if pose == "T" else 40.0)
    out = np.array([np.cos(drop), 0.0, -np.sin(drop)])
    upper = out + np.array([0.0, 0.06, 0.0])
    fore = out + np.array([0.0, -0.06, 0.0])
    return upper / np.linalg.norm(upper), fore / np.linalg.norm(fore)


def _generic(pose: str) -> dict[str, tuple[np.ndarray, np.ndarray, str | None]]:
    j: dict[str, tuple[np.ndarray, np.ndarray, str | None]] = {}
    p = np.array

    def add(key, head, tail, parent):
        j[key] = (p(head, float), p(tail, float), parent)

    add("root", (0, 0, 0), (0, 0.2, 0), None)
    add("hips", (0, 0.0, 0.95), (0, 0.0, 1.05), "root")
    add("spine", (0, 0.0, 1.05), (0, 0.01, 1.18), "hips")
    add("spine2", (0, 0.01, 1.18), (0, 0.01, 1.30), "spine")
    add("chest", (0, 0.01, 1.30), (0, 0.0, 1.47), "spine2")
    add("neck", (0, 0.0, 1.47), (0, -0.01, 1.58), "chest")
    add("head", (0, -0.01, 1.58), (0, -0.01, 1.75), "neck")
    add("head_end", (0, -0.01, 1.75), (0, -0.01, 1.80), "head")
    upper_dir, fore_dir = _arm_directions(pose)
    shoulder = p((0.19, 0.0, 1.44))
    elbow = shoulder + 0.29 * upper_dir
    wrist = elbow + 0.25 * fore_dir
    knuckles = wrist + 0.09 * fore_dir
    add("shoulder", (0.03, -0.02, 1.43), shoulder, "chest")
    add("upper_arm", shoulder, elbow, "shoulder")
    add("upper_twist", shoulder + 0.14 * upper_dir, elbow, "upper_arm")
    add("forearm", elbow, wrist, "upper_arm")
    add("hand", wrist, knuckles, "forearm")
    # Fingers spread across the palm; the thumb towards the front (-Y), so the palm
    # faces the floor in a T-pose (the body's side in a hanging pose).
    across = p((0.0, -1.0, 0.0))
    for k, finger in enumerate(FINGERS):
        if finger == "thumb":
            base = wrist + 0.03 * fore_dir + 0.035 * across
            step = 0.025 * (fore_dir + across) / np.linalg.norm(fore_dir + across)
            parent = "hand"
        else:
            base = knuckles + (0.03 - 0.02 * (k - 1)) * across
            step = 0.028 * fore_dir
            parent = "hand"
        for i in (1, 2, 3):
            key = f"{finger}.{i:02d}"
            add(key, base + (i - 1) * step, base + i * step, parent)
            parent = key
    hip = p((0.09, 0.0, 0.93))
    knee = p((0.09, -0.015, 0.50))
    ankle = p((0.09, 0.01, 0.08))
    ball = p((0.09, -0.11, 0.02))
    add("thigh", hip, knee, "hips")
    add("shin", knee, ankle, "thigh")
    add("foot", ankle, ball, "shin")
    add("toe", ball, (0.09, -0.18, 0.015), "foot")
    return j


_SIDED = {
    "shoulder",
    "upper_arm",
    "upper_twist",
    "forearm",
    "hand",
    "thigh",
    "shin",
    "foot",
    "toe",
    *(f"{f}.{i:02d}" for f in FINGERS for i in (1, 2, 3)),
}

_MIXAMO_FINGER = {
    "thumb": "Thumb",
    "f_index": "Index",
    "f_middle": "Middle",
    "f_ring": "Ring",
    "f_pinky": "Pinky",
}
_VROID_FINGER = {**_MIXAMO_FINGER, "f_pinky": "Little"}
_UNREAL_FINGER = {
    "thumb": "thumb",
    "f_index": "index",
    "f_middle": "middle",
    "f_ring": "ring",
    "f_pinky": "pinky",
}


def _name(kind: str, key: str, side: str | None) -> str | None:
    """The bone name ``kind`` gives the generic joint ``key`` (None: the kind has none)."""
    finger, _, joint = key.partition(".")
    if kind == "mixamo":
        s = {"L": "Left", "R": "Right"}.get(side, "")
        centre = {
            "hips": "Hips",
            "spine": "Spine",
            "spine2": "Spine1",
            "chest": "Spine2",
            "neck": "Neck",
            "head": "Head",
            "head_end": "HeadTop_End",
        }
        limbs = {
            "shoulder": "Shoulder",
            "upper_arm": "Arm",
            "forearm": "ForeArm",
            "hand": "Hand",
            "thigh": "UpLeg",
            "shin": "Leg",
            "foot": "Foot",
            "toe": "ToeBase",
        }
        if key in centre:
            return "mixamorig:" + centre[key]
        if key in limbs:
            return f"mixamorig:{s}{limbs[key]}"
        if finger in _MIXAMO_FINGER:
            return f"mixamorig:{s}Hand{_MIXAMO_FINGER[finger]}{int(joint)}"
        return None
    if kind == "unreal":
        s = (side or "").lower()
        centre = {
            "root": "root",
            "hips": "pelvis",
            "spine": "spine_01",
            "spine2": "spine_02",
            "chest": "spine_03",
            "neck": "neck_01",
            "head": "head",
        }
        limbs = {
            "shoulder": "clavicle",
            "upper_arm": "upperarm",
            "upper_twist": "upperarm_twist_01",
            "forearm": "lowerarm",
            "hand": "hand",
            "thigh": "thigh",
            "shin": "calf",
            "foot": "foot",
            "toe": "ball",
        }
        if key in centre:
            return centre[key]
        if key in limbs:
            return f"{limbs[key]}_{s}"
        if finger in _UNREAL_FINGER:
            return f"{_UNREAL_FINGER[finger]}_{joint}_{s}"
        return None
    if kind == "vrm":
        centre = {
            "hips": "J_Bip_C_Hips",
            "spine": "J_Bip_C_Spine",
            "spine2": "J_Bip_C_Chest",
            "chest": "J_Bip_C_UpperChest",
            "neck": "J_Bip_C_Neck",
            "head": "J_Bip_C_Head",
        }
        limbs = {
            "shoulder": "Shoulder",
            "upper_arm": "UpperArm",
            "forearm": "LowerArm",
            "hand": "Hand",
            "thigh": "UpperLeg",
            "shin": "LowerLeg",
            "foot": "Foot",
            "toe": "ToeBase",
        }
        if key in centre:
            return centre[key]
        if key in limbs:
            return f"J_Bip_{side}_{limbs[key]}"
        if finger in _VROID_FINGER:
            return f"J_Bip_{side}_{_VROID_FINGER[finger]}{int(joint)}"
        return None
    raise ValueError(kind)


@dataclass(frozen=True)
class Humanoid:
    """A skeleton in armature space: bones parent-first, with roll hints."""

    kind: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    heads: np.ndarray  # (B, 3) armature space
    tails: np.ndarray
    z_hints: np.ndarray  # (B, 3) local Z axis hints (roll)
    expected: dict[str, str]  # role -> bone name the detection should find
    fbx: bool  # stored as an FBX import stores it

    @property
    def object_matrix(self) -> np.ndarray:
        """The armature object's world matrix (4, 4)."""
        m = np.eye(4)
        if self.fbx:
            # rotation 90 degrees about X, scale 0.01: local Y up, centimetres
            m[:3, :3] = 0.01 * np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
        return m

    def world(self, points: np.ndarray) -> np.ndarray:
        m = self.object_matrix
        return np.asarray(points) @ m[:3, :3].T + m[:3, 3]


_CORE_ROLE = {
    "hips": "hips",
    "spine": "spine",
    "chest": "chest",
    "neck": "neck",
    "head": "head",
    "shoulder": "shoulder",
    "upper_arm": "upper_arm",
    "forearm": "forearm",
    "hand": "hand",
    "thigh": "thigh",
    "shin": "shin",
    "foot": "foot",
    "toe": "toe",
}


def humanoid(kind: str, pose: str = "T", fbx: bool = False) -> Humanoid:
    """A skeleton named as ``kind`` ("mixamo", "unreal", "vrm", or "unnamed": bones
    ``bone.000`` ...) names it, in a ``pose`` ("T" or "A") rest pose."""
    joints = _generic(pose)
    entries = []  # (generic key, side, head, tail, parent (key, side))
    for key, (head, tail, parent) in joints.items():
        if key in _SIDED:
            for side, sign in (("L", 1.0), ("R", -1.0)):
                mirror = np.array([sign, 1.0, 1.0])
                parent_side = side if parent in _SIDED else None
                entries.append((key, side, head * mirror, tail * mirror, (parent, parent_side)))
        else:
            entries.append((key, None, head, tail, (parent, None)))
    naming = "mixamo" if kind == "unnamed" else kind
    named = []
    for key, side, head, tail, parent in entries:
        name = _name(naming, key, side)
        if name is not None or kind == "unnamed":
            named.append((key, side, name, head, tail, parent))
    present = {(key, side) for key, side, *_ in named}
    # a joint the kind has no bone for hands its children to its own parent
    parent_of = {(k, s): p for k, s, _n, _h, _t, p in named}
    for key, side, _head, _tail, parent in entries:
        parent_of.setdefault((key, side), parent)

    def resolve(parent):
        while parent[0] is not None and parent not in present:
            parent = parent_of[parent]
        return parent

    order: list[int] = []
    keyed = {(k, s): i for i, (k, s, *_rest) in enumerate(named)}
    seen: set[int] = set()

    def visit(i: int) -> None:
        if i in seen:
            return
        parent = resolve(named[i][5])
        if parent[0] is not None:
            visit(keyed[parent])
        seen.add(i)
        order.append(i)

    for i in range(len(named)):
        visit(i)
    # Shuffle-free but not Lucy-like: in "unnamed", names say nothing.
    names = []
    for rank, i in enumerate(order):
        names.append(f"bone.{rank:03d}" if kind == "unnamed" else named[i][2])
    index_of = {order_i: rank for rank, order_i in enumerate(order)}
    parents = []
    expected = {}
    heads, tails, hints = [], [], []
    for rank, i in enumerate(order):
        key, side, _, head, tail, parent = named[i]
        parent = resolve(parent)
        parents.append(index_of[keyed[parent]] if parent[0] is not None else -1)
        heads.append(head)
        tails.append(tail)
        # Rolls unlike Lucy's: local Z towards +Z for the arms, +X (outward) elsewhere.
        hints.append((0.0, 0.0, 1.0) if key in ("upper_arm", "forearm", "hand") else (1.0, 0, 0))
        base = key.split(".")[0] if "." in key else key
        role = _CORE_ROLE.get(key)
        if role is None and base in FINGERS:
            role = key
        if role is not None:
            expected[f"{role}.{side}" if side else role] = names[rank]
    heads = np.array(heads)
    tails = np.array(tails)
    hints = np.array(hints, float)
    if fbx:
        to_local = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]) / 0.01
        heads, tails, hints = heads @ to_local.T, tails @ to_local.T, hints @ to_local.T * 0.01
    if kind == "unnamed":
        # hierarchy finds the body, not the fingers
        expected = {r: b for r, b in expected.items() if r.split(".")[0] not in FINGERS}
    return Humanoid(kind, tuple(names), tuple(parents), heads, tails, hints, expected, fbx)


def feet_from_root(rig: Humanoid) -> Humanoid:
    """``rig`` with both feet (and the toes on them) hanging from its top bone, not from
    the shins: the IK rig whose foot controls are its foot bones, its IK constraints
    dropped by an export (Quaternius' glTF characters: Root > Foot.L)."""
    top = rig.parents.index(-1)
    feet = {rig.expected[f"foot.{side}"] for side in "LR"}
    parents = tuple(top if n in feet else p for n, p in zip(rig.names, rig.parents, strict=True))
    return replace(rig, parents=parents)


def build_armature(bpy, name: str, rig: Humanoid):
    """``rig`` built as an armature object ``name`` in the context scene (Blender-side
    tests only: it needs ``bpy``, passed in by the caller's fixture)."""
    from mathutils import Matrix, Vector

    arm = bpy.data.objects.new(name, bpy.data.armatures.new(name))
    bpy.context.scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    edit = arm.data.edit_bones
    for bone_name, head, tail, parent, hint in zip(
        rig.names, rig.heads, rig.tails, rig.parents, rig.z_hints, strict=True
    ):
        eb = edit.new(bone_name)
        eb.head, eb.tail = Vector(head), Vector(tail)
        eb.align_roll(Vector(hint))
        if parent >= 0:
            eb.parent = edit[rig.names[parent]]
    bpy.ops.object.mode_set(mode="OBJECT")
    arm.matrix_world = Matrix([list(row) for row in rig.object_matrix])
    return arm
