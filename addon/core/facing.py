"""Which way a rig faces, from its anatomy, and whether its sides are where they say.

The core works with the character facing -Y, its left at +X (left = up x facing). Rigs do
not all stand so: a VRM 0.x model after Blender's glTF import faces +Y with an identity
object rotation. :func:`estimate_facing` finds the facing from the rest joint heads
(never the tails, which importers make up), in this order of evidence:

1. ``"toes"``: the toes are forward of the ankles (each foot's farthest joint head below
   the ankle, from the ankle; with no roles known, each leg's low joint nearest the hips
   is its ankle; both feet must agree and reach 3% of the height). A foot with no joint
   below its ankle (a BVH's foot ends in an end site) gives no evidence;
2. ``"mesh"``: the mesh's feet reach farther forward of the ankles (toe tips) than back
   (heels), where the rig has a mesh (the ankles: the feet's roles, else each side's
   lowest joint);
3. ``"sides"``: bones named left and right, left = up x facing;
4. ``"default"``: -Y.

It gives the yaw (radians about +Z) that turns the rig to face -Y; yaws within 15
degrees of a quarter turn are snapped to it (rigs are built on the axes; a toe turned
out should not turn the character). :func:`mirrored_roles` then checks a map's sides
against the anatomy. Positions in metres (any unit: only ratios matter), Z up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

_TOE_REACH: Final = 0.03  # a foot's toes reach this far forward of the ankle (x height)
_SNAP: Final = math.radians(15.0)
_SIDE_PAIRS: Final = ("thigh", "shin", "foot", "upper_arm", "forearm", "hand", "shoulder")


@dataclass(frozen=True)
class Facing:
    """``forward`` (3,): the unit horizontal direction the rig faces, in the frame its
    heads were given in; ``yaw``: radians about +Z that turn it to face -Y; ``evidence``:
    ``"toes"``, ``"mesh"``, ``"sides"`` or ``"default"``."""

    forward: np.ndarray
    yaw: float
    evidence: str

    def describe(self) -> str:
        degrees = math.degrees(self.yaw)
        return f"faces ({self.forward[0]:+.2f}, {self.forward[1]:+.2f}) by the {self.evidence}" + (
            f", turned {degrees:+.0f} degrees to face -Y" if self.yaw else ""
        )


def yaw_to_face_minus_y(forward: np.ndarray) -> float:
    """Radians about +Z turning horizontal ``forward`` onto -Y, snapped to a quarter turn
    within 15 degrees of one, in (-pi, pi]."""
    yaw = -math.pi / 2 - math.atan2(float(forward[1]), float(forward[0]))
    quarter = round(yaw / (math.pi / 2)) * (math.pi / 2)
    if abs(yaw - quarter) < _SNAP:
        yaw = quarter
    yaw = math.remainder(yaw, 2 * math.pi)
    if yaw <= -math.pi + 1e-12:
        yaw += 2 * math.pi
    return 0.0 if abs(yaw) < 1e-12 else yaw


def turn(points: np.ndarray, yaw: float) -> np.ndarray:
    """``points`` (..., 3) turned by ``yaw`` radians about +Z."""
    points = np.asarray(points, float)
    if not yaw:
        return points
    c, s = math.cos(yaw), math.sin(yaw)
    out = points.copy()
    out[..., 0] = c * points[..., 0] - s * points[..., 1]
    out[..., 1] = s * points[..., 0] + c * points[..., 1]
    return out


def _facing(forward: np.ndarray, evidence: str) -> Facing:
    forward = np.array([forward[0], forward[1], 0.0]) / float(np.hypot(forward[0], forward[1]))
    return Facing(forward, yaw_to_face_minus_y(forward), evidence)


def _children(parents: Sequence[int]) -> list[list[int]]:
    children: list[list[int]] = [[] for _ in parents]
    for b, p in enumerate(parents):
        if p >= 0:
            children[int(p)].append(b)
    return children


def _below(b: int, children: list[list[int]]) -> list[int]:
    found, stack = [], list(children[b])
    while stack:
        bone = stack.pop()
        found.append(bone)
        stack.extend(children[bone])
    return found


def _depth(b: int, parents: Sequence[int]) -> int:
    depth = 0
    while parents[b] >= 0:
        b, depth = int(parents[b]), depth + 1
    return depth


def _span(heads: np.ndarray) -> float:
    return max(float(np.ptp(heads[:, 2])), 1e-9)


def toes_forward(
    parents: Sequence[int], heads: np.ndarray, roles: Mapping[str, int]
) -> np.ndarray | None:
    """The mean horizontal ankle -> toes vector of the feet ``roles`` names (the farthest
    head below each ankle: the toe, its end), or None when a foot has none that reaches
    3% of the height forward or the feet disagree."""
    heads = np.asarray(heads, float)
    children = _children(parents)
    reaches = []
    for side in "LR":
        foot = roles.get(f"foot.{side}")
        if foot is None:
            return None
        below = _below(foot, children)
        if not below:
            return None
        offsets = heads[below, :2] - heads[foot, :2]
        reaches.append(offsets[int(np.argmax(np.linalg.norm(offsets, axis=1)))])
    return _agreeing(reaches, _span(heads))


def _agreeing(reaches: list[np.ndarray], span: float) -> np.ndarray | None:
    a, b = reaches
    if min(np.linalg.norm(a), np.linalg.norm(b)) < _TOE_REACH * span or float(a @ b) <= 0:
        return None
    return 0.5 * (a + b)


def _lowest_each_side(heads: np.ndarray) -> tuple[int, int] | None:
    """The lowest head on each side of the widest horizontal axis of the heads (the
    ankles of a rig whose feet end there), or None when a side has none."""
    span = _span(heads)
    flat = heads[:, :2] - heads[:, :2].mean(axis=0)
    across = flat @ np.linalg.svd(flat, full_matrices=False)[2][0]
    lowest = []
    for sign in (1.0, -1.0):
        side = np.flatnonzero(sign * across > 0.02 * span)
        if len(side) == 0:
            return None
        lowest.append(int(side[np.argmin(heads[side, 2])]))
    return lowest[0], lowest[1]


def _legs_by_hierarchy(parents: Sequence[int], heads: np.ndarray) -> np.ndarray | None:
    """Toes forward with no roles known: the two sides split across the widest horizontal
    axis of the heads; each side's leg is the subtree of the first bone off the middle on
    the path to its lowest head; its toes are the low head farthest from its knee line."""
    span = _span(heads)
    floor = float(heads[:, 2].min())
    flat = heads[:, :2] - heads[:, :2].mean(axis=0)
    _, _, axes = np.linalg.svd(flat, full_matrices=False)
    lateral = axes[0]
    across = flat @ lateral
    children = _children(parents)
    reaches = []
    for sign in (1.0, -1.0):
        side = np.flatnonzero(sign * across > 0.02 * span)
        if len(side) == 0:
            return None
        lowest = int(side[np.argmin(heads[side, 2])])
        path = [lowest]
        while parents[path[-1]] >= 0:
            path.append(int(parents[path[-1]]))
        off = [b for b in reversed(path) if sign * across[b] > 0.02 * span]
        leg = [off[0], *_below(off[0], children)]
        low = [b for b in leg if heads[b, 2] < floor + 0.12 * span]
        # the ankle: the low joint nearest the hips; the toes hang below it
        depth = {b: _depth(b, parents) for b in low}
        ankle = min(low, key=lambda b: depth[b])
        toes = [b for b in _below(ankle, children) if b in depth]
        if not toes:
            return None
        offsets = heads[toes, :2] - heads[ankle, :2]
        offsets = offsets - np.outer(offsets @ lateral, lateral)  # forward only, not across
        reaches.append(offsets[int(np.argmax(np.linalg.norm(offsets, axis=1)))])
    return _agreeing(reaches, span)


def feet_in_mesh(
    heads: np.ndarray, roles: Mapping[str, int], surface: np.ndarray | None
) -> np.ndarray | None:
    """The mean horizontal ankle -> toe tip vector of the mesh's feet: for each foot
    ``roles`` names, of the mesh vertices below its ankle, within 12% of the height of it
    and nearer it than the other ankle, the one farthest forward or back of it (across
    the ankles taken out: the toe tip, where a heel reaches a third as far); None without
    a mesh, where a foot has no such vertex, or the feet disagree."""
    if surface is None or len(surface) == 0:
        return None
    heads = np.asarray(heads, float)
    surface = np.asarray(surface, float)
    span = _span(heads)
    if "foot.L" not in roles or "foot.R" not in roles:
        return None
    ankles = {side: heads[roles[f"foot.{side}"]] for side in "LR"}
    across = ankles["L"][:2] - ankles["R"][:2]
    if np.linalg.norm(across) < 1e-9 * span:
        return None
    across /= np.linalg.norm(across)
    reaches = []
    for side, other in (("L", "R"), ("R", "L")):
        ankle = ankles[side]
        low = surface[surface[:, 2] < ankle[2], :2]
        # this foot's vertices: nearer its ankle than the other's, forward or back only
        offsets = low - ankle[:2]
        near = np.linalg.norm(offsets, axis=1) < np.linalg.norm(low - ankles[other][:2], axis=1)
        offsets = offsets[near & (np.linalg.norm(offsets, axis=1) < 0.12 * span)]
        offsets = offsets - np.outer(offsets @ across, across)
        if len(offsets) == 0:
            return None
        reaches.append(offsets[int(np.argmax(np.linalg.norm(offsets, axis=1)))])
    return _agreeing(reaches, span)


def _sides_forward(heads: np.ndarray, roles: Mapping[str, int]) -> np.ndarray | None:
    left = [
        heads[roles[f"{r}.L"]] - heads[roles[f"{r}.R"]]
        for r in _SIDE_PAIRS
        if f"{r}.L" in roles and f"{r}.R" in roles
    ]
    if not left:
        return None
    lateral = np.mean(left, axis=0)
    if np.hypot(lateral[0], lateral[1]) < 0.02 * _span(heads):
        return None
    # left = up x facing, so facing = left x up
    return np.array([lateral[1], -lateral[0], 0.0])


def estimate_facing(
    parents: Sequence[int],
    heads: np.ndarray,
    roles: Mapping[str, int] | None = None,
    surface: np.ndarray | None = None,
) -> Facing:
    """Which way the rig faces (see the module docstring). ``parents`` (B,) index or -1,
    ``heads`` (B, 3) rest joint heads, Z up; ``roles``: role -> bone index already known
    (from names), or None; ``surface`` (V, 3): the rig's mesh at rest in the same frame,
    or None."""
    heads = np.asarray(heads, float)
    roles = dict(roles or {})
    if len(heads) >= 2:
        forward = toes_forward(parents, heads, roles) if roles else None
        if forward is None and len(heads) >= 8:
            forward = _legs_by_hierarchy(parents, heads)
        if forward is not None:
            return _facing(forward, "toes")
        feet = roles
        if ("foot.L" not in roles or "foot.R" not in roles) and len(heads) >= 8:
            lowest = _lowest_each_side(heads)
            feet = {"foot.L": lowest[0], "foot.R": lowest[1]} if lowest else roles
        forward = feet_in_mesh(heads, feet, surface)
        if forward is not None:
            return _facing(forward, "mesh")
        forward = _sides_forward(heads, roles)
        if forward is not None:
            return _facing(forward, "sides")
    return Facing(np.array([0.0, -1.0, 0.0]), 0.0, "default")


def mirrored_roles(heads: np.ndarray, roles: Mapping[str, int]) -> list[str]:
    """The limb roles (``thigh``, ``hand`` ...) whose ``.L`` bone is on the character's
    right (lower X than its ``.R`` bone) in a frame facing -Y (left +X)."""
    heads = np.asarray(heads, float)
    return [
        role
        for role in _SIDE_PAIRS
        if f"{role}.L" in roles
        and f"{role}.R" in roles
        and heads[roles[f"{role}.L"], 0] < heads[roles[f"{role}.R"], 0]
    ]
