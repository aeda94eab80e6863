"""Read a character description for the core out of any armature (Blender adapter).

The core works on plain arrays (:class:`..core.character.Character`); this gathers them
from an armature object in the rest pose, whatever its current pose: bone heads, tails
and rest orientations (``Bone.matrix_local``) in parent-first order, taken into the
character frame (:mod:`..core.character_frame`: metres, Z up, facing -Y, soles on the
floor) from the object's rotation and scale, so an FBX or BVH import works as it is, and
turned about the up axis where the rig stands facing elsewhere (a VRM 0.x after glTF
import faces +Y): the facing comes from the anatomy (:mod:`..core.facing`), and a map
whose left bones sit on the character's right is refused naming them. Tails an importer
made up are put back on the body (:func:`..core.bone_map.plausible_tails`); the floor is
the mesh's lowest point below the ankles where the rig has a mesh.

Which bone plays which role comes from, in order: a bone map given by the caller, the one
stored on the armature (``Armature.lucy.bone_map``, edited in the Lucy tab), or
detection (:func:`..core.bone_map.detect_bone_map`), which trusts the VRM humanoid the
VRM add-on keeps on the armature (:func:`vrm_addon_bone_map`) where there is one.
Landmarks are the ``LM-*`` empties parented to the armature's bones; those missing are
placed automatically (:func:`..core.landmarks.place_landmarks`, on the rig's mesh where
it has one), and
:func:`create_landmark_empties` makes them empties the animator can move.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ...common import rotation_arrays as quat
from ..core.bone_map import (
    ROLES,
    BoneMap,
    BoneMapError,
    Detection,
    check_sides,
    detect_bone_map,
    plausible_tails,
)
from ..core.character import REQUIRED_ROLES, Character, CharacterError
from ..core.character_frame import CharacterFrame
from ..core.facing import Facing, estimate_facing, turn
from ..core.landmarks import LANDMARK_NAMES, place_landmarks, toe_tip
from ..core.vrm_humanoid import KIND as VRM_KIND
from ..core.vrm_humanoid import bone_map_from_humanoid, humanoid_roles

LANDMARK_PREFIX = "LM-"
LANDMARK_COLLECTION = "Lucy landmarks"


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


@dataclass(frozen=True)
class RestSkeleton:
    """An armature's rest bones in parent-first order, in the character frame."""

    names: tuple[str, ...]
    parents: tuple[int, ...]
    heads: np.ndarray  # (B, 3) metres
    tails: np.ndarray  # (B, 3)
    orientations: np.ndarray  # (B, 4) rest bone matrices (w, x, y, z)
    z_axes: np.ndarray  # (B, 3) rest local Z axes (roll)
    frame: CharacterFrame


def world_matrix(obj: bpy.types.Object) -> Matrix:
    """``obj.matrix_world`` from its own channels up the parent chain, so a transform
    set by a script is seen before the depsgraph has evaluated it."""
    if obj.parent is None:
        return obj.matrix_basis.copy()
    if obj.parent_type != "OBJECT":
        return obj.matrix_world.copy()
    return world_matrix(obj.parent) @ obj.matrix_parent_inverse @ obj.matrix_basis


def rest_skeleton(
    arm_obj: bpy.types.Object,
    frame: CharacterFrame | None = None,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> RestSkeleton:
    """The rest bones of ``arm_obj`` in ``frame`` (default: the object's rotation and
    scale, no floor offset yet); tails an importer made up put back on the body, inside
    ``bounds`` (the mesh's rest box in armature space, :func:`_mesh_bounds`) where given."""
    if frame is None:
        try:
            frame = CharacterFrame.from_matrix(np.array(world_matrix(arm_obj)))
        except ValueError as error:
            raise CharacterError(f"armature {arm_obj.name!r}: {error}") from None
    bones = _parent_first(arm_obj.data.bones)
    names = tuple(b.name for b in bones)
    index = {n: i for i, n in enumerate(names)}
    parents = tuple(index[b.parent.name] if b.parent else -1 for b in bones)
    heads = np.array([tuple(b.head_local) for b in bones], float).reshape(-1, 3)
    tails = np.array([tuple(b.tail_local) for b in bones], float).reshape(-1, 3)
    tails = plausible_tails(parents, heads, tails, bounds)  # not where an importer made them
    orientations = np.array([tuple(b.matrix_local.to_quaternion()) for b in bones], float)
    z_axes = np.array([tuple(b.matrix_local.col[2][:3]) for b in bones], float).reshape(-1, 3)
    return RestSkeleton(
        names,
        parents,
        frame.points_to_character(heads),
        frame.points_to_character(tails),
        frame.orientations_to_character(orientations.reshape(-1, 4)),
        quat.rotate(frame.rotation, z_axes),
        frame,
    )


def facing_skeleton(
    arm_obj: bpy.types.Object, bone_map: BoneMap | None = None
) -> tuple[RestSkeleton, Facing, np.ndarray | None]:
    """The rest skeleton turned to face -Y (:meth:`CharacterFrame.turned` by the yaw
    :func:`..core.facing.estimate_facing` finds from the anatomy and the mesh, with
    ``bone_map``'s roles where given), that facing, and the rig's mesh at rest in the
    skeleton's frame (None without one)."""
    raw = rest_surface(arm_obj)
    skeleton = rest_skeleton(arm_obj, bounds=_mesh_bounds(raw))
    surface = None if raw is None else skeleton.frame.points_to_character(raw)
    index = {n: i for i, n in enumerate(skeleton.names)}
    roles = {}
    if bone_map is not None:
        roles = {r: index[b] for r, b in bone_map.bones.items() if b in index}
    facing = estimate_facing(skeleton.parents, skeleton.heads, roles, surface)
    if facing.yaw:
        skeleton = rest_skeleton(arm_obj, skeleton.frame.turned(facing.yaw), _mesh_bounds(raw))
        surface = None if surface is None else turn(surface, facing.yaw)
    return skeleton, facing, surface


def _standing(
    skeleton: RestSkeleton, bones: Mapping[str, str], surface: np.ndarray | None = None
) -> RestSkeleton:
    """The skeleton moved so that its rest soles stand on the floor (Z = 0): the lowest
    point of the mesh below the ankles where it has one (``surface``, character frame),
    else the lowest foot and toe joint (heads, and tails put back on the body)."""
    index = {n: i for i, n in enumerate(skeleton.names)}
    feet = [
        index[bones[r]]
        for r in ("foot.L", "foot.R", "toe.L", "toe.R")
        if r in bones and bones[r] in index
    ]
    if not feet:
        return skeleton
    lowest = float(min(skeleton.heads[feet, 2].min(), skeleton.tails[feet, 2].min()))
    if surface is not None and len(surface):
        ankles = [index[bones[r]] for r in ("foot.L", "foot.R") if bones.get(r) in index]
        below = surface[surface[:, 2] < skeleton.heads[ankles, 2].max()] if ankles else surface
        if len(below):
            lowest = float(below[:, 2].min())
    frame = skeleton.frame.standing_on_floor(lowest)
    shift = frame.offset - skeleton.frame.offset
    return RestSkeleton(
        skeleton.names,
        skeleton.parents,
        skeleton.heads + shift,
        skeleton.tails + shift,
        skeleton.orientations,
        skeleton.z_axes,
        frame,
    )


# --------------------------------------------------------------------------------------
def stored_bone_map(arm_obj: bpy.types.Object) -> BoneMap | None:
    """The bone map kept on the armature (``Armature.lucy.bone_map``), or None if empty."""
    settings = getattr(arm_obj.data, "lucy", None)
    if settings is None or len(settings.bone_map) == 0:
        return None
    bones = {item.role: item.bone for item in settings.bone_map if item.bone}
    return BoneMap(bones, settings.bone_map_kind or "custom")


def store_bone_map(arm_obj: bpy.types.Object, bone_map: BoneMap) -> None:
    """Keep ``bone_map`` on the armature: one row per role (the unmapped ones empty), so
    the Lucy tab lists every role and what is still unmapped."""
    settings = arm_obj.data.lucy
    settings.bone_map.clear()
    for role in ROLES:
        item = settings.bone_map.add()
        item.role = role
        item.bone = bone_map.bones.get(role, "")
    settings.bone_map_kind = bone_map.kind


def _snake(name: str) -> str:
    return "".join(f"_{c.lower()}" if c.isupper() else c for c in name)


def _path(obj, path: str, default=None):
    """``obj.a.b.c`` for ``path`` "a.b.c" by ``getattr``, or ``default`` where a step is
    missing (the VRM add-on's data, read without importing it)."""
    for name in path.split("."):
        obj = getattr(obj, name, None)
        if obj is None:
            return default
    return obj


def vrm_addon_bone_map(arm_obj: bpy.types.Object) -> BoneMap | None:
    """The humanoid bones the VRM add-on (VRM-Addon-for-Blender) keeps on the armature
    after importing a ``.vrm``, as a map of kind ``"vrm-metadata"``; None without it.

    Read with ``getattr`` only (the add-on is never imported). VRM 1.0:
    ``Armature.vrm_addon_extension.vrm1.humanoid.human_bones``, an attribute per bone
    (``left_upper_leg.node.bone_name``); VRM 0.x: ``...vrm0.humanoid.human_bones``, a
    collection of ``bone`` (``leftUpperLeg``) and ``node.bone_name``. The version
    ``spec_version`` names is read first."""
    extension = getattr(arm_obj.data, "vrm_addon_extension", None)
    if extension is None:
        return None
    present = set(arm_obj.data.bones.keys())
    order = (1, 0) if str(getattr(extension, "spec_version", "1.0")).startswith("1") else (0, 1)
    for version in order:
        human = _path(extension, f"vrm{version}.humanoid.human_bones")
        if human is None:
            continue
        if version == 1:
            names = (*humanoid_roles(1), "chest", "upperChest")
            pairs = [(n, _path(human, f"{_snake(n)}.node.bone_name", "")) for n in names]
        else:
            pairs = [(str(_path(i, "bone", "")), _path(i, "node.bone_name", "")) for i in human]
        found = {name: bone for name, bone in pairs if name and bone in present}
        if found:
            try:
                return bone_map_from_humanoid(found, version)
            except BoneMapError as error:
                raise CharacterError(f"armature {arm_obj.name!r}: VRM humanoid: {error}") from None
    return None


def detect_armature_bone_map(
    arm_obj: bpy.types.Object, metadata: BoneMap | None = None
) -> Detection:
    """Detect the roles of ``arm_obj``'s bones: the VRM humanoid the file named
    (``metadata``, e.g. read from the ``.vrm`` by :mod:`..core.vrm_humanoid`, else where
    the VRM add-on keeps it), then names and hierarchy. The rig may face any way (its
    ``Detection.facing``); raises ``CharacterError`` when named sides are mirrored."""
    raw = rest_surface(arm_obj)
    skeleton = rest_skeleton(arm_obj, bounds=_mesh_bounds(raw))
    try:
        return detect_bone_map(
            skeleton.names,
            skeleton.parents,
            skeleton.heads,
            skeleton.tails,
            metadata if metadata is not None else vrm_addon_bone_map(arm_obj),
            None if raw is None else skeleton.frame.points_to_character(raw),
        )
    except BoneMapError as error:
        raise CharacterError(f"armature {arm_obj.name!r}: {error}") from None


def _completed(arm_obj: bpy.types.Object, bone_map: BoneMap) -> BoneMap:
    if bone_map.kind == VRM_KIND and bone_map.missing_required():
        return detect_armature_bone_map(arm_obj, bone_map).bone_map
    return bone_map


def bone_map_for(
    arm_obj: bpy.types.Object, bone_map: BoneMap | Mapping[str, str] | None = None
) -> BoneMap:
    """The bone map to use: ``bone_map`` (a plain dict overrides single roles of the
    detected map), else the stored one, else the detected one (the VRM humanoid where
    the file names one, names, hierarchy). A VRM humanoid given (kind
    ``"vrm-metadata"``) that leaves required roles out (VRM 1.0 may leave out the neck
    and chest) is completed by detection."""
    if isinstance(bone_map, BoneMap):
        return _completed(arm_obj, bone_map)
    base = stored_bone_map(arm_obj)
    if base is None:
        base = detect_armature_bone_map(arm_obj).bone_map
    base = _completed(arm_obj, base)
    if bone_map:
        bones = {r: b for r, b in base.bones.items() if b not in bone_map.values()}
        bones.update(bone_map)
        base = BoneMap(bones, "custom")
    return base


# --------------------------------------------------------------------------------------
def _rest_tail_matrix(arm_obj: bpy.types.Object, bone) -> Matrix:
    return bone.matrix_local @ Matrix.Translation((0.0, bone.length, 0.0))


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
        rest = _rest_tail_matrix(arm_obj, bone) @ obj.matrix_parent_inverse @ obj.matrix_basis
        out.append((_landmark_name(obj.name), bone.name, tuple(rest.translation)))
    return out


def _landmark_name(object_name: str) -> str:
    # A second character's empties get Blender's ".001" suffixes: "LM-palm.L.001".
    base, dot, number = object_name.rpartition(".")
    return base if dot and number.isdigit() and len(number) == 3 else object_name


def rest_surface(arm_obj: bpy.types.Object) -> np.ndarray | None:
    """Rest vertices (V, 3) of the meshes the armature moves (armature modifier, or
    parented to it or its bones), in armature space; None if it has none."""
    vertices, _bones = rest_surface_parts(arm_obj, carriers=False)
    return vertices


def rest_surface_parts(
    arm_obj: bpy.types.Object, carriers: bool = True
) -> tuple[np.ndarray | None, list[str]]:
    """:func:`rest_surface` and, per vertex, the bone that carries it: the parent bone of
    a mesh parented to a bone (Lucy's bone meshes), else the vertex group of the largest
    weight that names a bone (a skinned mesh), else "" (a vertex no bone moves alone).
    ``carriers`` False skips the per-vertex walk (the list is then empty)."""
    inverse = world_matrix(arm_obj).inverted()
    chunks, carried = [], []
    names = set(arm_obj.data.bones.keys())
    for obj in bpy.data.objects:
        if obj.type != "MESH":
            continue
        deformed = any(m.type == "ARMATURE" and m.object == arm_obj for m in obj.modifiers)
        carrier = ""
        if obj.parent == arm_obj and obj.parent_type == "BONE":
            bone = arm_obj.data.bones.get(obj.parent_bone)
            if bone is None:
                continue
            to_armature = _rest_tail_matrix(arm_obj, bone) @ obj.matrix_parent_inverse
            to_armature = to_armature @ obj.matrix_basis
            carrier = bone.name
        elif deformed or obj.parent == arm_obj:
            to_armature = inverse @ world_matrix(obj)
        else:
            continue
        count = len(obj.data.vertices)
        if count == 0:
            continue
        co = np.empty(count * 3, dtype=np.float32)
        obj.data.vertices.foreach_get("co", co)
        m = np.array(to_armature)
        co = co.reshape(-1, 3).astype(float)
        chunks.append(co @ m[:3, :3].T + m[:3, 3])
        if not carriers:
            continue
        carried += _heaviest_bones(obj, names) if deformed and not carrier else [carrier] * count
    return (np.concatenate(chunks) if chunks else None), carried


def _heaviest_bones(obj: bpy.types.Object, bone_names: set[str]) -> list[str]:
    """Per vertex of a skinned mesh: the bone whose vertex group weighs it most ("" for
    none)."""
    group_bone = [g.name if g.name in bone_names else "" for g in obj.vertex_groups]
    out = []
    for vertex in obj.data.vertices:
        best, weight = "", 0.0
        for element in vertex.groups:
            if element.group < len(group_bone) and element.weight > weight:
                name = group_bone[element.group]
                if name:
                    best, weight = name, element.weight
        out.append(best)
    return out


def _mesh_bounds(surface: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The corners (low, high) of rest vertices (V, 3), or None without any."""
    if surface is None or len(surface) == 0:
        return None
    return surface.min(axis=0), surface.max(axis=0)


def _prepared(arm_obj, resolved: BoneMap) -> tuple[RestSkeleton, np.ndarray | None]:
    """The skeleton facing -Y, its sides checked against the anatomy, standing on the
    floor; and the mesh in the same frame (None without one)."""
    skeleton, facing, surface = facing_skeleton(arm_obj, resolved)
    try:
        check_sides(resolved, skeleton.names, skeleton.heads, facing)
    except BoneMapError as error:
        raise CharacterError(f"armature {arm_obj.name!r}: {error}") from None
    standing = _standing(skeleton, resolved.bones, surface)
    if surface is not None:
        surface = surface + (standing.frame.offset - skeleton.frame.offset)
    return standing, surface


def _placed(skeleton: RestSkeleton, bones: Mapping[str, str], arm_obj, names, surface):
    try:
        return place_landmarks(
            skeleton.names, skeleton.parents, skeleton.heads, skeleton.tails, bones, surface, names
        )
    except KeyError as error:
        raise CharacterError(f"armature {arm_obj.name!r}: {error.args[0]}") from None


def _missing_required(bone_map: BoneMap, arm_obj) -> None:
    missing = [r for r in REQUIRED_ROLES if r not in bone_map.bones]
    if missing:
        raise CharacterError(
            f"armature {arm_obj.name!r}: no bone for role {missing[0]!r}"
            + (f" (nor {', '.join(missing[1:])})" if len(missing) > 1 else "")
            + ": map it in the Lucy tab (Bone Map) or with lucy bake --bone-map FILE.json"
        )


def character_from_armature(
    arm_obj: bpy.types.Object, bone_map: BoneMap | Mapping[str, str] | None = None
) -> Character:
    """The core's character description of ``arm_obj`` (rest pose, character frame).

    ``bone_map``: a :class:`..core.bone_map.BoneMap`, or role -> bone name overrides of
    the stored or detected map (see :func:`bone_map_for`). Landmarks missing as empties
    are placed automatically. Raises ``core.character.CharacterError`` naming a missing
    role, landmark or bone.
    """
    resolved = bone_map_for(arm_obj, bone_map)
    _missing_required(resolved, arm_obj)
    skeleton, surface = _prepared(arm_obj, resolved)
    frame = skeleton.frame
    landmarks = [
        (name, bone, tuple(frame.points_to_character(np.array(position))))
        for name, bone, position in landmark_rest_positions(arm_obj)
    ]
    have = {lm[0] for lm in landmarks}
    wanted = [n for n in LANDMARK_NAMES if n not in have]
    if wanted and all(resolved.bones[r] in skeleton.names for r in REQUIRED_ROLES):
        placed = _placed(skeleton, resolved.bones, arm_obj, wanted, surface)
        landmarks += [(lm.name, lm.bone, lm.position) for lm in placed]
    bones = [
        (name, tuple(skeleton.heads[i]), tuple(skeleton.tails[i]), None, tuple(skeleton.z_axes[i]))
        for i, name in enumerate(skeleton.names)
    ]
    bones = [
        (name, head, tail, skeleton.names[p] if p >= 0 else None, z)
        for (name, head, tail, _, z), p in zip(bones, skeleton.parents, strict=True)
    ]
    # Every role named: one left unmapped stays so (no fallback to a bone that happens
    # to be called like the role).
    roles = {role: resolved.bones.get(role, "") for role in ROLES}
    character = Character.from_bones(
        bones,
        landmarks,
        bone_map=roles,
        rest_orientations=dict(zip(skeleton.names, skeleton.orientations, strict=True)),
        frame=frame,
        toe_tips=_toe_tips(skeleton, resolved.bones, surface),
    )
    return character.with_body(_body_parts(arm_obj, surface))


def _body_parts(arm_obj: bpy.types.Object, surface: np.ndarray | None) -> dict[str, np.ndarray]:
    """Bone name -> the rest vertices (V, 3) it carries, in the character frame (the
    rows of ``surface``, which :func:`rest_surface_parts` lists in the same order)."""
    if surface is None or len(surface) == 0:
        return {}
    _vertices, carriers = rest_surface_parts(arm_obj)
    labels = np.array(carriers, dtype=object)
    if len(labels) != len(surface):
        return {}
    return {bone: surface[labels == bone] for bone in set(carriers) if bone}


def _toe_tips(
    skeleton: RestSkeleton, bones: Mapping[str, str], surface: np.ndarray | None
) -> dict[str, tuple]:
    """Side -> the toe tip (metres, character frame) where the rest mesh shows it
    (:func:`..core.landmarks.toe_tip`): the shoe's end, which a glTF import's made-up
    toe tail (straight up) does not give; empty without a mesh."""
    if surface is None or len(surface) == 0:
        return {}
    index = {name: i for i, name in enumerate(skeleton.names)}
    top = float(skeleton.heads[:, 2].max())  # the scale of the search: about the height
    tips = {}
    for side in ("L", "R"):
        ankle = index.get(bones.get(f"foot.{side}", ""))
        if ankle is None:
            continue
        ball = index.get(bones.get(f"toe.{side}", ""))
        tip = toe_tip(
            surface,
            skeleton.heads[ankle],
            None if ball is None else skeleton.heads[ball],
            top,
        )
        if tip is not None:
            tips[side] = tuple(float(v) for v in tip)
    return tips


def create_landmark_empties(
    arm_obj: bpy.types.Object,
    bone_map: BoneMap | Mapping[str, str] | None = None,
    replace: bool = False,
) -> list[bpy.types.Object]:
    """Make the landmarks ``arm_obj`` lacks (all of them with ``replace``) as ``LM-*``
    empties parented to their bones, where :func:`..core.landmarks.place_landmarks` puts
    them; the animator can move them, and the next bake or live session reads them."""
    resolved = bone_map_for(arm_obj, bone_map)
    _missing_required(resolved, arm_obj)
    existing = {
        _landmark_name(o.name): o
        for o in arm_obj.children
        if o.name.startswith(LANDMARK_PREFIX) and o.parent_type == "BONE"
    }
    if replace:
        for obj in existing.values():
            bpy.data.objects.remove(obj)
        existing = {}
    wanted = [n for n in LANDMARK_NAMES if n not in existing]
    if not wanted:
        return []
    skeleton, surface = _prepared(arm_obj, resolved)
    placed = _placed(skeleton, resolved.bones, arm_obj, wanted, surface)
    collection = bpy.data.collections.get(LANDMARK_COLLECTION)
    if collection is None:
        collection = bpy.data.collections.new(LANDMARK_COLLECTION)
    if collection.name not in bpy.context.scene.collection.children:
        bpy.context.scene.collection.children.link(collection)
    world = world_matrix(arm_obj)
    made = []
    for lm in placed:
        bone = arm_obj.data.bones[lm.bone]
        position = skeleton.frame.points_to_armature(np.array(lm.position))
        empty = bpy.data.objects.new(lm.name, None)
        empty.empty_display_type = "SPHERE"
        empty.empty_display_size = 0.01
        collection.objects.link(empty)
        empty.parent = arm_obj
        empty.parent_type = "BONE"
        empty.parent_bone = lm.bone
        empty.matrix_parent_inverse = (world @ _rest_tail_matrix(arm_obj, bone)).inverted()
        empty.matrix_basis = Matrix.Translation(world @ Vector(tuple(position)))
        made.append(empty)
    return made
