"""Landmarks placed automatically from a character's mapped bones (and its mesh).

The correspondence tables and the contact refinement need named points on the body
surface (:data:`LANDMARK_NAMES`: top of the head, face, chin, chest, shoulders, hips,
knees, palms, soles). Lucy's builder places hers by hand; for any other rig
:func:`place_landmarks` estimates each from the rest skeleton: a point at a fixed place
relative to the bones (in proportion to the character's height), then, where a mesh
surface is given, moved out along the same direction to the outermost surface point
near that line. The animator can move the result (the Blender adapter makes them
empties parented to the bones).

Pure function of rest geometry: character frame (metres, Z up, facing -Y, left +X,
floor Z = 0). The palm faces the side the thumb closes towards, which is the body's
side in the neutral hanging pose and the floor in a T-pose, so any rest pose works.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat

SIDES: Final = ("L", "R")
LANDMARK_NAMES: Final = (
    "LM-head_top",
    "LM-face",
    "LM-chin",
    "LM-chest",
    *(
        f"LM-{part}.{side}"
        for part in ("shoulder", "hip", "knee", "palm", "sole")
        for side in SIDES
    ),
)

# Offsets as fractions of the character's height (from human proportions; Lucy's
# hand-placed landmarks are within a centimetre of these at her scale).
_SHOULDER_UP = 0.03
_SHOULDER_FORWARD = 0.01
_HIP_OUT = 0.05
_HIP_UP = 0.07
_KNEE_FORWARD = 0.03
_CHEST_DEPTH = 0.08
_PALM_THICKNESS = 0.011
_SKULL_MIN = 0.12  # skull base to vertex at least this fraction of the skull base height
_SURFACE_RADIUS = 0.02  # half-width of the search line through the mesh (of the height)
_SURFACE_REACH = 2.5  # search up to this many times the estimated depth
_FOOT_HALF_WIDTH = 0.05  # a shoe's vertices lie this near its foot's line (of the height)
_FOOT_REACH = 0.25  # and no further ahead of the ball than this (of the height)


@dataclass(frozen=True)
class PlacedLandmark:
    """A landmark: its name, the bone that carries it, its rest position (metres)."""

    name: str
    bone: str
    position: tuple[float, float, float]


def _unit(v) -> np.ndarray:
    return quat.unit(np.asarray(v, float))


def surface_point(
    surface: np.ndarray | None,
    origin: np.ndarray,
    direction: np.ndarray,
    depth: float,
    radius: float,
) -> np.ndarray:
    """The outermost surface point along ``direction`` from ``origin`` (within ``radius``
    of the line and ``_SURFACE_REACH * depth`` of the origin), or ``origin + depth *
    direction`` without a surface or a vertex near the line. Metres."""
    direction = _unit(direction)
    estimate = origin + depth * direction
    if surface is None or len(surface) == 0:
        return estimate
    rel = surface - origin
    along = rel @ direction
    off_line = np.linalg.norm(rel - along[:, None] * direction, axis=1)
    near = (off_line < radius) & (along > 0) & (along < _SURFACE_REACH * max(depth, radius))
    if not near.any():
        return estimate
    return origin + float(along[near].max()) * direction


def toe_tip(
    surface: np.ndarray | None, ankle: np.ndarray, ball: np.ndarray | None, height: float
) -> np.ndarray | None:
    """The toe tip (3,) metres, rest character frame: the furthest point of the mesh
    ahead of the ball of the foot (``ball``, the toe bone's head; None: none mapped, then
    ahead of the ankle, forward -Y) along the flat ankle-to-ball direction, among the
    vertices below the ankle and within ``_FOOT_HALF_WIDTH`` x ``height`` (m) of that
    line sideways (the shoe, not the other foot nor the leg); at the ball's height. None
    without a surface, or when no vertex of it lies there: the skeleton then has to tell
    (an importer's made-up toe tail says nothing of where the shoe ends)."""
    if surface is None or len(surface) == 0:
        return None
    ankle = np.asarray(ankle, float)
    origin = ankle if ball is None else np.asarray(ball, float)
    flat = np.array([1.0, 1.0, 0.0])
    run = (origin - ankle) * flat
    direction = _unit(run) if np.linalg.norm(run) > 1e-6 else np.array([0.0, -1.0, 0.0])
    rel = (surface - origin) * flat
    along = rel @ direction
    sideways = np.linalg.norm(rel - along[:, None] * direction, axis=1)
    near = (surface[:, 2] < ankle[2]) & (sideways < _FOOT_HALF_WIDTH * height)
    near &= (along > 0) & (along < _FOOT_REACH * height)
    if not near.any():
        return None
    return origin + float(along[near].max()) * direction


def _toward_children(b: int, children: list[list[int]], heads, tails) -> np.ndarray:
    """Where a bone points: to the mean of its children's heads (an imported bone's own
    tail may point anywhere), else to its tail."""
    kids = [c for c in children[b] if np.linalg.norm(heads[c] - heads[b]) > 1e-6]
    end = heads[kids].mean(axis=0) if kids else tails[b]
    return end


def place_landmarks(
    bone_names: Sequence[str],
    parents: Sequence[int],
    heads: np.ndarray,
    tails: np.ndarray,
    roles: Mapping[str, str],
    surface: np.ndarray | None = None,
    names: Sequence[str] = LANDMARK_NAMES,
) -> tuple[PlacedLandmark, ...]:
    """Estimated rest positions of ``names`` (see the module docstring).

    ``roles``: role -> bone name (a :class:`.bone_map.BoneMap`'s ``bones``, the
    required roles mapped); ``surface`` (V, 3): the character's mesh vertices at rest,
    or None. Raises ``KeyError`` naming a required role that is not mapped.
    """
    heads = np.asarray(heads, float)
    tails = np.asarray(tails, float)
    index = {name: i for i, name in enumerate(bone_names)}
    children: list[list[int]] = [[] for _ in bone_names]
    for b, p in enumerate(parents):
        if p >= 0:
            children[p].append(b)

    def bone(role: str) -> int:
        if role not in roles or roles[role] not in index:
            raise KeyError(f"landmarks: role {role!r} has no bone")
        return index[roles[role]]

    def head(role: str) -> np.ndarray:
        return heads[bone(role)]

    head_bone = bone("head")
    # The top of the head: the highest point of the head bone and what hangs from it.
    stack, points = [head_bone], [tails[head_bone]]
    while stack:
        b = stack.pop()
        points += [heads[b], tails[b]]
        stack.extend(children[b])
    points = np.array(points)
    skull_base = heads[head_bone]
    skull = max(float(points[:, 2].max() - skull_base[2]), _SKULL_MIN * float(skull_base[2]))
    height = float(skull_base[2] + skull)
    radius = _SURFACE_RADIUS * height
    up = np.array([0.0, 0.0, 1.0])
    forward = np.array([0.0, -1.0, 0.0])
    out: dict[str, PlacedLandmark] = {}

    def put(name: str, role_or_bone: str, position: np.ndarray) -> None:
        bone_name = roles.get(role_or_bone, role_or_bone)
        out[name] = PlacedLandmark(name, bone_name, tuple(float(v) for v in position))

    top_origin = np.array([skull_base[0], skull_base[1], skull_base[2] + 0.5 * skull])
    put("LM-head_top", "head", surface_point(surface, top_origin, up, 0.5 * skull, radius))
    face_origin = skull_base + up * (0.35 * skull)
    put("LM-face", "head", surface_point(surface, face_origin, forward, 0.6 * skull, radius))
    chin_origin = skull_base - up * (0.2 * skull)
    chin_role = "jaw" if "jaw" in roles and roles["jaw"] in index else "head"
    put("LM-chin", chin_role, surface_point(surface, chin_origin, forward, 0.5 * skull, radius))

    chest, neck = head("chest"), head("neck")
    chest_origin = chest + 0.4 * (neck - chest)
    put(
        "LM-chest",
        "chest",
        surface_point(surface, chest_origin, forward, _CHEST_DEPTH * height, radius),
    )
    for side, sign in (("L", 1.0), ("R", -1.0)):
        shoulder = head(f"upper_arm.{side}")
        carrier = f"shoulder.{side}" if f"shoulder.{side}" in roles else "chest"
        put(
            f"LM-shoulder.{side}",
            carrier,
            surface_point(
                surface,
                shoulder + forward * (_SHOULDER_FORWARD * height),
                up,
                _SHOULDER_UP * height,
                radius,
            ),
        )
        hip_origin = head(f"thigh.{side}") + up * (_HIP_UP * height)
        put(
            f"LM-hip.{side}",
            "hips",
            surface_point(surface, hip_origin, [sign, 0.0, 0.0], _HIP_OUT * height, radius),
        )
        put(
            f"LM-knee.{side}",
            f"thigh.{side}",
            surface_point(surface, head(f"shin.{side}"), forward, _KNEE_FORWARD * height, radius),
        )
        put(
            f"LM-palm.{side}",
            f"hand.{side}",
            _palm(side, sign, roles, index, heads, tails, children, surface, height, radius),
        )
        ankle = head(f"foot.{side}")
        toe_role = (
            f"toe.{side}" if f"toe.{side}" in roles and roles[f"toe.{side}"] in index else None
        )
        toe_tip = tails[bone(toe_role)] if toe_role else tails[bone(f"foot.{side}")]
        sole = ankle + 0.3 * (toe_tip - ankle)
        sole[2] = 0.0
        put(f"LM-sole.{side}", f"foot.{side}", sole)
    return tuple(out[name] for name in names if name in out)


def _palm(side, sign, roles, index, heads, tails, children, surface, height, radius):
    """The palm centre: 60% along the palm (wrist to the middle finger's base), on the
    side the thumb closes towards, out by the palm's thickness."""
    hand = index[roles[f"hand.{side}"]]
    wrist = heads[hand]
    knuckle = None
    for role in (f"f_middle.01.{side}", f"f_index.01.{side}", f"f_ring.01.{side}"):
        if role in roles and roles[role] in index:
            knuckle = heads[index[roles[role]]]
            break
    if knuckle is None or np.linalg.norm(knuckle - wrist) < 1e-6:
        knuckle = _toward_children(hand, children, heads, tails)
    along = knuckle - wrist
    palm_length = float(np.linalg.norm(along))
    if palm_length < 1e-6:
        along, palm_length = np.array([0.0, 0.0, -1.0]), 0.05 * height
    direction = along / palm_length
    thumb_role = f"thumb.01.{side}"
    normal = None
    if thumb_role in roles and roles[thumb_role] in index:
        thumb = index[roles[thumb_role]]
        t = tails[thumb] - wrist
        t = t - np.dot(t, direction) * direction
        if np.linalg.norm(t) > 1e-6:
            # left: cross(hand, thumb); the right hand is the mirror image
            normal = np.cross(direction, t) if side == "L" else np.cross(t, direction)
    if normal is None:
        # Palms face the body's middle and down: in towards the thighs when hanging,
        # down in a T-pose.
        guess = np.array([-sign, 0.0, -1.0])
        normal = guess - np.dot(guess, direction) * direction
    normal = _unit(normal)
    centre = wrist + direction * (0.6 * palm_length)
    return surface_point(surface, centre, normal, _PALM_THICKNESS * height, radius)
