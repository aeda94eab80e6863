"""Which bone of a rig plays which role: detection from names and hierarchy, and presets.

The core finds bones by *role* (:data:`.character.REQUIRED_ROLES` and
:data:`.character.OPTIONAL_ROLES`: ``hips``, ``upper_arm.L`` ...). A :class:`BoneMap`
maps roles to one armature's bone names. :func:`detect_bone_map` finds it without help:

1. by names, against every known rig kind (:mod:`.rig_names`: Lucy, Rigify metarig and
   generated ``DEF-`` bones, Mixamo, Unreal mannequin, VRM/VRoid, CMU BVH as Blender's
   importer builds it), keeping the kind that matches the most roles;
2. by hierarchy, for the required roles names did not find: a walk from the hips along
   the chains that end at the feet, the top of the head and the farthest points of the
   arms; left and right from the X position once the rig is turned to face -Y (its
   left is then +X).

A map the file names for itself (a VRM humanoid, :mod:`.vrm_humanoid`) comes first.
Which way the rig faces comes from its anatomy (:mod:`.facing`); a map whose left bones
sit on the character's right is refused naming them. Rest tails an importer made up
are put back on the body (:func:`plausible_tails`) before any length is measured.

The result lists what stayed unmapped. Presets are JSON (:meth:`BoneMap.save`,
:meth:`BoneMap.load`); a bad preset raises :class:`BoneMapError` naming the field.

Geometry: metres (or any one unit: only relative sizes matter for the walk), Z up; the
rig may face any way (see :mod:`.character_frame` for the frame the core works in).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np

from ...common.files import FileReadError, read_json_file
from .character import OPTIONAL_ROLES, REQUIRED_ROLES
from .facing import Facing, estimate_facing, mirrored_roles, turn
from .rig_names import RigNames, bvh_cmu, lucy, mixamo, rigify_deform, rigify_metarig, unreal, vrm

ROLES: Final = REQUIRED_ROLES + OPTIONAL_ROLES
RIG_KINDS: Final[tuple[RigNames, ...]] = (
    lucy.NAMES,
    rigify_metarig.NAMES,
    rigify_deform.NAMES,
    mixamo.NAMES,
    unreal.NAMES,
    vrm.NAMES,
    bvh_cmu.MOTIONBUILDER,
    bvh_cmu.MAX,
    bvh_cmu.DAZ,
)
PRESET_FORMAT: Final = "lucy-bone-map"
PRESET_VERSION: Final = 1

# Hierarchy walk thresholds, as fractions of the rig's height.
_LONG_LEG_BONE = 0.12  # thigh and shin are longer (hip-joint offsets are shorter)
LONG_ARM_BONE = 0.06  # upper arm and forearm (or their first twist part) are longer
_COLLAR_START = 0.06  # a collar bone's head is this close to the middle, an upper arm's not
_HEAD_TOP_FRACTION = 0.97  # a bone starting above this is a head-top end bone, not the head


class BoneMapError(ValueError):
    """A bone map or preset that cannot be used; the message names the field or role."""


def plain_name(name: str) -> str:
    """A bone name without namespace (``mixamorig1:Hips`` -> ``hips``), lower case."""
    for separator in (":", "|"):
        name = name.rpartition(separator)[2]
    return name.lower()


@dataclass(frozen=True)
class BoneMap:
    """Role -> bone name for one rig. ``kind`` says where it came from (a rig kind of
    :mod:`.rig_names`, ``"hierarchy"``, ``"custom"`` for an edited one)."""

    bones: Mapping[str, str]
    kind: str = "custom"

    def __post_init__(self) -> None:
        _check_bones(dict(self.bones), "bones")

    def unmapped(self) -> tuple[str, ...]:
        """Every role (required and optional) with no bone, in role order."""
        return tuple(role for role in ROLES if role not in self.bones)

    def missing_required(self) -> tuple[str, ...]:
        return tuple(role for role in REQUIRED_ROLES if role not in self.bones)

    def missing_bones(self, bone_names: Sequence[str]) -> dict[str, str]:
        """Roles whose bone is not among ``bone_names`` (role -> bone name)."""
        present = set(bone_names)
        return {role: bone for role, bone in self.bones.items() if bone not in present}

    def with_bone(self, role: str, bone: str | None) -> BoneMap:
        """A copy with ``role`` mapped to ``bone`` (``None`` or "" unmaps it)."""
        bones = dict(self.bones)
        if bone:
            bones[role] = bone
        else:
            bones.pop(role, None)
        return BoneMap(bones, "custom")

    # ----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        ordered = {role: self.bones[role] for role in ROLES if role in self.bones}
        return {
            "format": PRESET_FORMAT,
            "version": PRESET_VERSION,
            "kind": self.kind,
            "bones": ordered,
        }

    @classmethod
    def from_dict(cls, data: object, source: str = "bone map") -> BoneMap:
        """From :meth:`to_dict`'s form; raises :class:`BoneMapError` naming the field."""
        if not isinstance(data, dict):
            raise BoneMapError(f"{source}: expected a JSON object, got {type(data).__name__}")
        if data.get("format") != PRESET_FORMAT:
            raise BoneMapError(
                f"{source}: field 'format': expected {PRESET_FORMAT!r}, got {data.get('format')!r}"
            )
        if data.get("version") != PRESET_VERSION:
            raise BoneMapError(
                f"{source}: field 'version': expected {PRESET_VERSION}, got {data.get('version')!r}"
            )
        kind = data.get("kind", "custom")
        if not isinstance(kind, str):
            raise BoneMapError(f"{source}: field 'kind': expected a string, got {kind!r}")
        bones = data.get("bones")
        if not isinstance(bones, dict):
            raise BoneMapError(
                f"{source}: field 'bones': expected an object of role -> bone name, "
                f"got {type(bones).__name__}"
            )
        try:
            return cls(dict(bones), kind)
        except BoneMapError as error:
            raise BoneMapError(f"{source}: {error}") from None

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: str | Path) -> BoneMap:
        path = Path(path)
        try:
            data = read_json_file(path, "bone map")
        except FileReadError as error:
            raise BoneMapError(str(error)) from None
        return cls.from_dict(data, str(path))


def _check_bones(bones: dict, where: str) -> None:
    owner: dict[str, str] = {}
    for role, bone in bones.items():
        if role not in ROLES:
            raise BoneMapError(
                f"field '{where}.{role}': unknown role (roles: {', '.join(ROLES[:17])}, "
                "shoulder/toe/jaw and fingers such as f_index.01.L)"
            )
        if not isinstance(bone, str) or not bone:
            raise BoneMapError(f"field '{where}.{role}': expected a bone name, got {bone!r}")
        if bone in owner:
            raise BoneMapError(
                f"field '{where}.{role}': bone {bone!r} already plays role {owner[bone]!r}"
            )
        owner[bone] = role


# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Detection:
    """What :func:`detect_bone_map` found: the map, how each role was found
    (``"metadata"``, ``"name"`` or ``"hierarchy"``), the roles left unmapped, each rig
    kind's name score, and which way the rig faces."""

    bone_map: BoneMap
    found_by: Mapping[str, str]
    unmapped: tuple[str, ...]
    missing_required: tuple[str, ...]
    scores: Mapping[str, int] = field(default_factory=dict)
    # Which way the rig faces as given, and the yaw that turns it to face -Y.
    facing: Facing | None = None

    @property
    def yaw(self) -> float:
        """Radians about +Z that turn the rig as given to face -Y (0: it does)."""
        return self.facing.yaw if self.facing is not None else 0.0

    @property
    def complete(self) -> bool:
        """Every required role has a bone (the character can be built)."""
        return not self.missing_required

    def describe(self) -> str:
        by_hierarchy = [r for r, how in self.found_by.items() if how == "hierarchy"]
        text = f"bone map: {self.bone_map.kind}, {len(self.bone_map.bones)} roles mapped"
        if by_hierarchy:
            text += f" ({len(by_hierarchy)} from the hierarchy: {', '.join(by_hierarchy)})"
        if self.missing_required:
            text += f"; required roles unmapped: {', '.join(self.missing_required)}"
        if self.facing is not None and self.facing.yaw:
            text += f"; the rig {self.facing.describe()}"
        return text


def map_by_names(bone_names: Sequence[str], rig: RigNames) -> dict[str, str]:
    """Role -> bone for the roles whose names ``rig`` knows (first candidate present)."""
    by_plain: dict[str, str] = {}
    for name in bone_names:
        by_plain.setdefault(plain_name(name), name)
    out: dict[str, str] = {}
    used: set[str] = set()
    for role, candidates in rig.bones.items():
        for candidate in candidates:
            bone = by_plain.get(plain_name(candidate))
            if bone is not None and bone not in used:
                out[role] = bone
                used.add(bone)
                break
    return out


def _name_score(mapping: Mapping[str, str]) -> int:
    # Required roles count double: a kind that names the whole body beats one that only
    # names fingers.
    return sum(2 if role in REQUIRED_ROLES else 1 for role in mapping)


def detect_bone_map(
    bone_names: Sequence[str],
    parents: Sequence[int],
    heads: np.ndarray,
    tails: np.ndarray,
    metadata: BoneMap | None = None,
    surface: np.ndarray | None = None,
) -> Detection:
    """Detect the role of each bone of a rig (see the module docstring).

    ``metadata``: the map the file names for itself (a VRM's humanoid,
    :mod:`.vrm_humanoid`), trusted where its bones exist (``found_by`` ``"metadata"``,
    the map keeps its kind); names and the walk fill the roles it leaves out.
    ``surface`` (V, 3): the rig's mesh at rest in the same frame (its feet tell the facing
    where the bones do not), or None.

    ``bone_names`` (B,), ``parents`` (B,) parent index or -1, ``heads`` and ``tails``
    (B, 3) rest positions, Z up, in metres (or any one unit). The rig may face any way:
    its facing comes from its anatomy (:func:`.facing.estimate_facing`), the walk runs
    with it turned to face -Y (left +X), and ``Detection.yaw`` says by how much. Raises
    :class:`BoneMapError` when bones named left sit on the character's right.
    """
    scores, best, best_kind = {}, {}, "hierarchy"
    for rig in RIG_KINDS:
        mapping = map_by_names(bone_names, rig)
        scores[rig.kind] = _name_score(mapping)
        if scores[rig.kind] > _name_score(best):
            best, best_kind = mapping, rig.kind
    found_by = dict.fromkeys(best, "name")
    mapping = dict(best)
    index = {name: i for i, name in enumerate(bone_names)}
    if metadata is not None:
        given = {r: b for r, b in metadata.bones.items() if b in index}
        mapping = {r: b for r, b in mapping.items() if b not in given.values()} | given
        found_by = {r: found_by.get(r, "name") for r in mapping} | dict.fromkeys(given, "metadata")
        best_kind = metadata.kind
    known = {role: index[bone] for role, bone in mapping.items()}
    heads = np.asarray(heads, float).reshape(-1, 3)
    tails = np.asarray(tails, float).reshape(-1, 3)
    facing = estimate_facing(parents, heads, known, surface)
    heads, tails = turn(heads, facing.yaw), turn(tails, facing.yaw)
    check_sides(BoneMap(mapping, best_kind), bone_names, heads, facing)
    if any(role not in mapping for role in REQUIRED_ROLES):
        walked = map_by_hierarchy(parents, heads, tails, known)
        used = set(mapping.values())
        named_hips = mapping.get("hips")
        if found_by.get("hips") == "name" and named_hips != bone_names[walked["hips"]]:
            del mapping["hips"]  # the walk found the bone the legs hang from above it
            used.discard(named_hips)
        for role, b in walked.items():
            if role not in mapping and bone_names[b] not in used:
                mapping[role] = bone_names[b]
                used.add(bone_names[b])
                found_by[role] = "hierarchy"
        if not best and metadata is None:
            best_kind = "hierarchy"
    bone_map = BoneMap(mapping, best_kind)
    return Detection(
        bone_map,
        found_by,
        bone_map.unmapped(),
        bone_map.missing_required(),
        scores,
        facing,
    )


def check_sides(
    bone_map: BoneMap, bone_names: Sequence[str], heads: np.ndarray, facing: Facing | None = None
) -> None:
    """Raise :class:`BoneMapError` when ``bone_map``'s left bones sit on the character's
    right. ``heads`` (B, 3) in a frame facing -Y (left +X), ``bone_names`` (B,) theirs;
    ``facing`` says how that was found (named in the message). Roles whose bones are not
    among ``bone_names`` are not checked."""
    index = {name: i for i, name in enumerate(bone_names)}
    roles = {role: index[bone] for role, bone in bone_map.bones.items() if bone in index}
    mirrored = mirrored_roles(heads, roles)
    if not mirrored:
        return
    how = f"the rig {facing.describe()}" if facing is not None else "the rig faces -Y"
    pairs = "; ".join(
        f"{r}.L {bone_map.bones[f'{r}.L']!r} at x {heads[roles[f'{r}.L'], 0]:+.3f}, "
        f"{r}.R {bone_map.bones[f'{r}.R']!r} at x {heads[roles[f'{r}.R'], 0]:+.3f}"
        for r in mirrored[:3]
    )
    raise BoneMapError(
        f"bone map ({bone_map.kind}): the bones for the left side sit on the character's "
        f"right ({pairs}; left is +x once {how}): the names or the map are mirrored; "
        "swap the sides in the Lucy tab (Bone Map) or give lucy bake --bone-map FILE.json"
    )


# --------------------------------------------------------------------------------------
def _path_to_root(b: int, parents: Sequence[int]) -> list[int]:
    path = []
    while b >= 0:
        path.append(b)
        b = parents[b]
    return path[::-1]


def _after(path: list[int], bone: int) -> list[int]:
    return path[path.index(bone) + 1 :] if bone in path else []


def map_by_hierarchy(
    parents: Sequence[int],
    heads: np.ndarray,
    tails: np.ndarray,
    known: Mapping[str, int] | None = None,
) -> dict[str, int]:
    """Roles (-> bone index) from the shape of the skeleton alone.

    The feet are the lowest tails on each side (X of the root's head splits the sides),
    the head the highest point near the middle, the hands the farthest points out from
    the middle that are not in a leg. The hips are the last bone the head's and both
    feet's chains share; along a leg the first two long bones are thigh and shin, then
    the foot and its most forward child, the toe; the arms branch from the chest; the
    neck is the bone above the chest. ``known`` roles (e.g. from names) are trusted,
    but for a ``hips`` the legs do not hang from, which gives way to the bone above it
    that both legs and the spine hang from.
    """
    out: dict[str, int] = dict(known or {})
    if len(parents) < 8:
        return out
    skeleton = _Skeleton.of(parents, heads, tails)
    # The head: the highest tail, preferring the middle.
    top_bone = int(np.argmax(skeleton.tails[:, 2] - np.abs(skeleton.dx)))
    top_path = skeleton.path_to_root(top_bone)
    foot_paths = _foot_paths(skeleton)
    if foot_paths is None:
        return out
    shared = [b for b in top_path if b in foot_paths["L"] and b in foot_paths["R"]]
    if not shared:
        return out
    hips = out.setdefault("hips", shared[-1])
    walked = shared[-1]
    if hips not in shared and parents[walked] >= 0 and walked in skeleton.path_to_root(hips):
        # a bone named like the hips that carries the spine only: the legs and the spine
        # hang from the one above it (Quaternius: Body > Hips > Abdomen, Body > UpperLeg)
        hips = out["hips"] = walked
    leg_bones = _map_legs(skeleton, foot_paths, hips, out)
    chest = _map_arms(skeleton, top_path, hips, leg_bones, out)
    if chest is not None and chest in top_path:
        _map_spine_neck_and_head(skeleton, top_path, hips, chest, out)
    return out


def plausible_tails(
    parents: Sequence[int],
    heads: np.ndarray,
    tails: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """``tails`` (B, 3) with those an importer made up put back on the body.

    A rest tail is only where a tool put the bone's end: Blender's glTF importer gives
    tails at arbitrary lengths (a head tail 21 m up, leg tails 41 m below the floor).
    A tail farther from its head than half the heads' extent, or outside the heads' box
    grown by a quarter of it, is moved along the bone to the distance of its farthest
    child's head (a leaf, whose end nothing shows: a quarter of its parent's length, at
    most a twentieth of the extent). Directions
    are kept (the bone's own axis); plausible tails are kept as they are.

    ``bounds``: (low, high) (3,) corners of the rig's mesh at rest, where it has one: a
    tail beyond them (by more than 1% of the heads' extent) is then pulled back along
    its bone onto them (Godette's head tail, made up 0.27 m long, sticks 14 cm out of
    the top of her head)."""
    heads = np.asarray(heads, float).reshape(-1, 3)
    tails = np.asarray(tails, float).reshape(-1, 3)
    if len(heads) == 0:
        return tails
    low, high = heads.min(axis=0), heads.max(axis=0)
    extent = max(float(np.max(high - low)), 1e-9)
    lengths = np.linalg.norm(tails - heads, axis=1)
    outside = np.any((tails < low - 0.25 * extent) | (tails > high + 0.25 * extent), axis=1)
    wrong = outside | (lengths > 0.5 * extent)
    if not wrong.any():
        return _inside(heads, tails, bounds, extent)
    children: list[list[int]] = [[] for _ in range(len(heads))]
    for b, p in enumerate(parents):
        if p >= 0:
            children[int(p)].append(b)
    fixed = tails.copy()
    new_lengths = lengths.copy()
    # parents before children where a leaf takes its parent's length
    for b in sorted(np.flatnonzero(wrong), key=lambda b: bool(children[b])):
        if children[b]:
            new_lengths[b] = max(np.linalg.norm(heads[children[b]] - heads[b], axis=1))
    for b in np.flatnonzero(wrong):
        if not children[b]:
            parent = int(parents[b])
            parent_length = new_lengths[parent] if parent >= 0 else extent
            new_lengths[b] = min(0.25 * parent_length, 0.05 * extent)
        direction = (tails[b] - heads[b]) / lengths[b] if lengths[b] > 0 else np.zeros(3)
        fixed[b] = heads[b] + new_lengths[b] * direction
    return _inside(heads, fixed, bounds, extent)


def _inside(heads: np.ndarray, tails: np.ndarray, bounds, extent: float) -> np.ndarray:
    """``tails`` pulled back along their bones into ``bounds`` grown by 1% of ``extent``
    (those whose head is inside); unchanged without bounds."""
    if bounds is None:
        return tails
    low = np.asarray(bounds[0], float) - 0.01 * extent
    high = np.asarray(bounds[1], float) + 0.01 * extent
    out = tails.copy()
    for b in np.flatnonzero(np.any((tails < low) | (tails > high), axis=1)):
        head, step = heads[b], tails[b] - heads[b]
        if np.any(head < low) or np.any(head > high):
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            limits = np.where(
                step > 0, (high - head) / step, np.where(step < 0, (low - head) / step, 1.0)
            )
        out[b] = head + float(np.clip(limits.min(), 0.0, 1.0)) * step
    return out


@dataclass(frozen=True)
class _Skeleton:
    """A rig's rest skeleton as :func:`map_by_hierarchy` walks it: ``parents`` (B,) index
    or -1, ``heads`` and ``tails`` (B, 3) (character frame), each bone's ``children``,
    ``centre_x`` (the roots' mean head X), ``floor`` and ``height`` (lowest Z and the
    span up from it, units of the rig), bone ``lengths`` (B,), and ``dx`` (B,) the tails'
    X from the centre (positive: the character's left)."""

    parents: list[int]
    heads: np.ndarray
    tails: np.ndarray
    children: list[list[int]]
    centre_x: float
    floor: float
    height: float
    lengths: np.ndarray
    dx: np.ndarray

    @classmethod
    def of(cls, parents: Sequence[int], heads: np.ndarray, tails: np.ndarray) -> _Skeleton:
        parents = [int(p) for p in parents]
        heads = np.asarray(heads, float)
        tails = plausible_tails(parents, heads, tails)
        children: list[list[int]] = [[] for _ in range(len(parents))]
        for b, p in enumerate(parents):
            if p >= 0:
                children[p].append(b)
        roots = [b for b in range(len(parents)) if parents[b] < 0]
        centre_x = float(np.mean(heads[roots, 0]))
        floor = float(min(heads[:, 2].min(), tails[:, 2].min()))
        top = float(max(heads[:, 2].max(), tails[:, 2].max()))
        return cls(
            parents=parents,
            heads=heads,
            tails=tails,
            children=children,
            centre_x=centre_x,
            floor=floor,
            height=max(top - floor, 1e-6),
            lengths=np.linalg.norm(tails - heads, axis=1),
            dx=tails[:, 0] - centre_x,
        )

    def path_to_root(self, b: int) -> list[int]:
        """The bones from the root down to ``b`` (both included)."""
        return _path_to_root(b, self.parents)

    def subtree(self, b: int) -> set[int]:
        """``b`` and every bone below it."""
        found: set[int] = set()
        stack = [b]
        while stack:
            bone = stack.pop()
            found.add(bone)
            stack.extend(self.children[bone])
        return found


def _foot_paths(skeleton: _Skeleton) -> dict[str, list[int]] | None:
    """Side -> the path from the root to that foot's lowest tail, or None when a side has
    no bone out from the middle."""
    height, tails = skeleton.height, skeleton.tails
    foot_paths = {}
    for side, sign in (("L", 1.0), ("R", -1.0)):
        candidates = np.flatnonzero(sign * skeleton.dx > 0.01 * height)
        if len(candidates) == 0:
            return None
        # Among the lowest tails (IK controls sit there too, and a rig's IK foot targets
        # hang from its root below where its leg chain ends), the one deepest in the tree.
        low_z = tails[candidates, 2].min()
        low = [int(b) for b in candidates if tails[b, 2] <= low_z + 0.05 * height]
        lowest = max(low, key=lambda b: (len(skeleton.path_to_root(b)), -tails[b, 2]))
        foot_paths[side] = skeleton.path_to_root(lowest)
    return foot_paths


def _map_legs(skeleton: _Skeleton, foot_paths, hips: int, out: dict[str, int]) -> set[int]:
    """Thigh, shin, foot and toe of each leg into ``out`` (roles already there are kept);
    returns the bones of the legs (each thigh and all below it)."""
    heads, tails, children = skeleton.heads, skeleton.tails, skeleton.children
    leg_bones: set[int] = set()
    for side, path in foot_paths.items():
        chain = _after(path, hips)
        long = [b for b in chain if skeleton.lengths[b] >= _LONG_LEG_BONE * skeleton.height]
        if len(long) < 2:
            continue
        thigh = out.setdefault(f"thigh.{side}", long[0])
        shin = out.setdefault(f"shin.{side}", long[1])
        below = _after(path, shin)
        if below:
            foot = out.setdefault(f"foot.{side}", below[0])
            forward = [c for c in children[foot] if tails[c, 1] < heads[foot, 1]]
            if forward and f"toe.{side}" not in out:
                out[f"toe.{side}"] = min(forward, key=lambda c: tails[c, 1])
        leg_bones |= skeleton.subtree(thigh)
    return leg_bones


def _map_arms(
    skeleton: _Skeleton, top_path: list[int], hips: int, leg_bones: set[int], out: dict[str, int]
) -> int | None:
    """Chest, shoulder, upper arm, forearm and hand of each arm into ``out`` (roles
    already there are kept): each arm's tip is the farthest tail out on its side below
    the hips that is not in a leg or the top path. Returns the chest (None if none)."""
    height, dx = skeleton.height, skeleton.dx
    below_hips = skeleton.subtree(hips)
    chest = out.get("chest")
    for side, sign in (("L", 1.0), ("R", -1.0)):
        candidates = [
            b
            for b in below_hips
            if b not in leg_bones and b not in top_path and sign * dx[b] > 0.05 * height
        ]
        if not candidates:
            continue
        # The farthest out; among bones as far out (an arm hanging straight down), the
        # one deepest in the tree, so the chain runs to the hand.
        reach = max(sign * dx[b] for b in candidates)
        far = [b for b in candidates if sign * dx[b] >= reach - 0.01 * height]
        tip = max(far, key=lambda b: (len(skeleton.path_to_root(b)), sign * dx[b]))
        path = skeleton.path_to_root(tip)
        on_top = [b for b in path if b in top_path]
        if not on_top or on_top[-1] == hips:
            continue
        branch = on_top[-1]
        if chest is None:
            chest = out.setdefault("chest", branch)
        _map_arm_chain(skeleton, _after(path, branch), side, out)
    return chest


def _map_arm_chain(skeleton: _Skeleton, chain: list[int], side: str, out: dict[str, int]) -> None:
    """Shoulder, upper arm, forearm and hand of one arm (``chain``: the bones from the
    chest's child out to the arm's tip) into ``out`` (roles already there are kept).

    A collar bone starts near the middle. The hand is where the fingers branch (three or
    more children that have children of their own) after two long bones; the upper arm
    and the forearm are the last two long bones before it, so a collar that starts
    farther out than the middle's threshold is still the shoulder, not the upper arm."""
    height, heads, children = skeleton.height, skeleton.heads, skeleton.children
    inner = [b for b in chain if abs(heads[b, 0] - skeleton.centre_x) < _COLLAR_START * height]
    if inner:
        out.setdefault(f"shoulder.{side}", inner[-1])
        chain = _after(chain, inner[-1])
    long = [b for b in chain if skeleton.lengths[b] >= LONG_ARM_BONE * height]
    hand = None
    for k, b in enumerate(chain):
        fingers = [c for c in children[b] if children[c]]
        if len(fingers) >= 3 and len([a for a in long if a in chain[:k]]) >= 2:
            hand = b
            break
    if hand is not None:
        before = chain[: chain.index(hand)]
        upper, forearm = [a for a in long if a in before][-2:]
        if upper != before[0]:
            out.setdefault(f"shoulder.{side}", before[before.index(upper) - 1])
    elif len(long) >= 2:
        upper, forearm = long[0], long[1]
        hand = next(iter(_after(chain, forearm)), None)
    else:
        return
    out.setdefault(f"upper_arm.{side}", upper)
    out.setdefault(f"forearm.{side}", forearm)
    if hand is not None:
        out.setdefault(f"hand.{side}", hand)


def _map_spine_neck_and_head(
    skeleton: _Skeleton, top_path: list[int], hips: int, chest: int, out: dict[str, int]
) -> None:
    """Spine (between the hips and the chest), neck and head (above the chest, below a
    head-top end bone: the first bone above the neck that branches, else the last) along
    the top path into ``out`` (roles already there are kept)."""
    between = top_path[top_path.index(hips) + 1 : top_path.index(chest)]
    if between:
        out.setdefault("spine", between[0])
    above = _after(top_path, chest)
    head_candidates = [
        b
        for b in above
        if skeleton.heads[b, 2] - skeleton.floor < _HEAD_TOP_FRACTION * skeleton.height
    ]
    if len(head_candidates) >= 2:
        out.setdefault("neck", head_candidates[0])
        # The skull is where the face, the eyes or the hair branch off; a rig whose head
        # carries nothing ends there (hair chains run on above it, to the top).
        branching = [b for b in head_candidates[1:] if len(skeleton.children[b]) >= 2]
        out.setdefault("head", branching[0] if branching else head_candidates[-1])
