"""The character as plain arrays: rest skeleton, segment lengths, offsets, landmarks.

Built from any armature's rest pose (bone heads, tails and rest orientations in armature
space, metres) and its landmarks; the Blender adapter ``addon/blender/character.py``
extracts these from an armature, the tests build them from ``rigs.lucy_layout``. Bones are
found by *role* (Lucy's bone names); ``bone_map`` renames roles to the armature's names.

Measures come from joint heads (and landmarks): an importer makes bone tails up (a glTF
import gives a head bone a tail 21 m up), so a tail counts only where it looks like
anatomy (:attr:`Character.height`, :meth:`Character.foot_points`,
:meth:`Character.pointing`).

Frames: armature space, Blender axes (Z up, the character faces -Y, its left is +X), the
floor at Z = 0. Rest orientations are Blender bone matrices (local Y along the bone) as
quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat
from ...common.body_volumes import BodyVolume, fit_body_volume
from .character_frame import CharacterFrame

REQUIRED_ROLES: Final = (
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "upper_arm.L",
    "forearm.L",
    "hand.L",
    "upper_arm.R",
    "forearm.R",
    "hand.R",
    "thigh.L",
    "shin.L",
    "foot.L",
    "thigh.R",
    "shin.R",
    "foot.R",
)
OPTIONAL_ROLES: Final = (
    "jaw",
    "shoulder.L",
    "shoulder.R",
    "toe.L",
    "toe.R",
    *(
        f"{finger}.{i:02d}.{side}"
        for side in "LR"
        for finger in ("thumb", "f_index", "f_middle", "f_ring", "f_pinky")
        for i in (1, 2, 3)
    ),
)
REQUIRED_LANDMARKS: Final = ("LM-palm.L", "LM-palm.R", "LM-sole.L", "LM-sole.R")


def _chain_above() -> dict[str, tuple[str, ...]]:
    above = {"spine": ("hips",), "chest": ("spine",), "neck": ("chest",), "head": ("neck",)}
    above["jaw"] = ("head",)
    for s in "LR":
        above |= {
            f"shoulder.{s}": ("chest",),
            f"upper_arm.{s}": (f"shoulder.{s}", "chest"),
            f"forearm.{s}": (f"upper_arm.{s}",),
            f"hand.{s}": (f"forearm.{s}",),
            f"thigh.{s}": ("hips",),
            f"shin.{s}": (f"thigh.{s}",),
            f"foot.{s}": (f"shin.{s}",),
            f"toe.{s}": (f"foot.{s}",),
        }
        for finger in ("thumb", "f_index", "f_middle", "f_ring", "f_pinky"):
            above[f"{finger}.01.{s}"] = (f"hand.{s}",)
            above[f"{finger}.02.{s}"] = (f"{finger}.01.{s}", f"hand.{s}")
            above[f"{finger}.03.{s}"] = (f"{finger}.02.{s}", f"{finger}.01.{s}", f"hand.{s}")
    return above


CHAIN_ABOVE: Final = _chain_above()
"""Role -> the roles above it in its chain, nearest first (the first mapped one is the
bone the role hangs from anatomically: the shin for the foot, the hips for a thigh)."""


def _ancestor(parents: list[int], bone: int, of: int) -> bool:
    """Whether ``bone`` is ``of`` or one of its ancestors in ``parents``."""
    while of >= 0:
        if of == bone:
            return True
        of = parents[of]
    return False


def kinematic_parents(parents, roles: dict[str, int]) -> list[int]:
    """Each bone's parent for the core's forward kinematics (indices, -1 for none): the
    rig's ``parents``, except a role bone whose anatomical parent (:data:`CHAIN_ABOVE`)
    is not among its rig ancestors (an IK rig's foot hanging from the root, its thigh
    from a body bone above the hips): it hangs from that bone, so its head is the solved
    joint (the ankle at the end of the shin), not a rest offset from the rig's parent."""
    out = [int(p) for p in parents]
    for role, bone in roles.items():
        above = next((roles[r] for r in CHAIN_ABOVE.get(role, ()) if r in roles), -1)
        if above < 0 or _ancestor(out, above, bone) or _ancestor(out, bone, above):
            continue  # already below it, or it hangs below this bone (no cycle made)
        out[bone] = above
    return out


def _parent_first(parents: list[int]) -> list[int]:
    """An order of the bones with every parent before its children (the given order
    where it already is)."""
    order: list[int] = []
    seen: set[int] = set()

    def visit(b: int) -> None:
        if b in seen:
            return
        seen.add(b)
        if parents[b] >= 0:
            visit(parents[b])
        order.append(b)

    for b in range(len(parents)):
        visit(b)
    return order


SKULL_RANGE: Final = (0.05, 0.40)
"""The top of the head lies this far (fractions of the head bone's head height) above
that head: a realistic skull is about 0.13 of it, a stylised (VRoid) one up to 0.35."""
SKULL_FRACTION: Final = 0.13
"""The skull above the head bone's head (fraction of its height) when nothing gives it."""
TOE_RANGE: Final = (0.15, 1.0)
"""A toe bone's horizontal run, as a fraction of the ankle-to-ball run (Lucy's 0.56)."""
TOE_FROM_BALL: Final = 0.45
"""The toe tip beyond the ball, as a fraction of the ankle-to-ball run, when unknown."""
FOOT_RANGE: Final = (0.05, 0.35)
"""A foot bone's horizontal run from the ankle, as a fraction of the leg's length."""
TOE_FROM_SOLE: Final = 2.5
"""The toe tip's run from the ankle as a multiple of the sole centre's, when unknown."""


def _forward(run: np.ndarray) -> float:
    """How far forward (-Y, metres) a horizontal run from the ankle reaches."""
    return float(-run[1])


def _plausible_run(run: np.ndarray, along: np.ndarray, bounds, scale: float) -> bool:
    """Whether a horizontal ``run`` (3,) metres is between ``bounds`` x ``scale`` long and
    within 45 degrees of ``along`` (or, when ``along`` has no length, of forward -Y)."""
    length = float(np.linalg.norm(run))
    if not bounds[0] * scale <= length <= bounds[1] * scale:
        return False
    reference = along if np.linalg.norm(along) > 1e-9 else np.array([0.0, -1.0, 0.0])
    return float(np.dot(run, reference)) > np.cos(np.pi / 4) * length * np.linalg.norm(reference)


BODY_PART_AXES: Final = {
    "hips": "spine",
    "spine": "chest",
    "chest": "neck",
    "thigh.L": "shin.L",
    "thigh.R": "shin.R",
}
"""The body parts a hand must not go into (pelvis, lower back, ribcage, thighs), each
along the direction from its role's joint to the next role's."""
ACROSS: Final = np.array([1.0, 0.0, 0.0])
"""A body volume's first semi-axis: the character's left-right (+X, its left)."""


class CharacterError(ValueError):
    """A character description that cannot be used; the message names the bone/role."""


@dataclass(frozen=True)
class Character:
    """A character's rest pose and the measures the retargeter needs (metres)."""

    bone_names: tuple[str, ...]  # armature bone names, parents before children
    roles: dict[str, int]  # role -> bone index
    parents: np.ndarray  # (B,) kinematic parent index, -1 for none (kinematic_parents)
    rest_heads: np.ndarray  # (B, 3)
    rest_tails: np.ndarray  # (B, 3)
    rest_orientations: np.ndarray  # (B, 4) bone matrices as (w, x, y, z)
    landmark_names: tuple[str, ...]
    landmark_bones: np.ndarray  # (L,) bone index
    landmark_rest: np.ndarray  # (L, 3)
    # How the armature's own space maps to this description's frame (identity for Lucy).
    frame: CharacterFrame = field(default_factory=CharacterFrame)
    # Side ("L", "R") -> the toe tip (3,) at rest where the mesh shows it (metres): the
    # toe's end where a bone tail an importer made up does not give it (foot_points).
    toe_tips: dict[str, np.ndarray] = field(default_factory=dict)
    # The body a hand must not go into (rest frame; :meth:`with_body`); empty: no mesh.
    body_volumes: tuple[BodyVolume, ...] = ()

    # ----------------------------------------------------------------------------------
    def with_body(self, part_vertices: dict[str, np.ndarray]) -> Character:
        """This character with its :attr:`body_volumes` fitted to ``part_vertices`` (bone
        name -> the rest vertices (V, 3) that bone carries, metres, this frame): one
        elliptic cylinder per :data:`BODY_PART_AXES` role whose bone carries vertices,
        along the anatomical direction from its joint to the next (joint heads: an
        importer's tails say nothing), its semi-axes across (left-right) and front-back."""
        volumes = []
        for role, toward in BODY_PART_AXES.items():
            if role not in self.roles or toward not in self.roles:
                continue
            bone = self.bone_names[self.roles[role]]
            vertices = part_vertices.get(bone)
            if vertices is None or len(vertices) < 4:
                continue
            volumes.append(
                fit_body_volume(bone, vertices, self.head(role), self.head(toward), ACROSS)
            )
        return replace(self, body_volumes=tuple(volumes))

    @classmethod
    def from_bones(
        cls,
        bones: list[tuple[str, tuple, tuple, str | None, tuple]],
        landmarks: list[tuple[str, str, tuple]],
        bone_map: dict[str, str] | None = None,
        rest_orientations: dict[str, np.ndarray] | None = None,
        frame: CharacterFrame | None = None,
        toe_tips: dict[str, tuple] | None = None,
    ) -> Character:
        """From ``bones`` = [(name, head, tail, parent, z_axis)] in parent-first order and
        ``landmarks`` = [(name, bone, position)] (metres, armature space).

        ``bone_map`` maps role -> bone name (identity by default); ``rest_orientations``
        gives exact bone matrices as quaternions (e.g. from Blender's ``matrix_local``);
        otherwise they are built from head, tail and the ``z_axis`` roll hint. Positions
        and orientations are already in the character frame; ``frame`` records how the
        armature's space maps to it (see :mod:`.character_frame`). ``toe_tips``: side
        -> the toe tip at rest where the mesh shows it (metres, character frame; see
        :meth:`foot_points`). A role bone that does not hang from its anatomical parent in
        the rig hangs from it in the character (:func:`kinematic_parents`; the bones then
        reordered parents first).
        """
        bone_map = dict(bone_map or {})
        names = tuple(b[0] for b in bones)
        index = {name: i for i, name in enumerate(names)}
        if len(index) != len(names):
            raise CharacterError("character: bone names are not unique")
        parents = np.array([index.get(b[3], -1) if b[3] else -1 for b in bones])
        for b, p in zip(bones, parents, strict=True):
            if b[3] and b[3] not in index:
                raise CharacterError(f"character bone {b[0]!r}: unknown parent {b[3]!r}")
            if p >= index[b[0]]:
                raise CharacterError(f"character bone {b[0]!r}: parent listed after the child")
        named = {
            r: index[bone_map.get(r, r)]
            for r in (*REQUIRED_ROLES, *OPTIONAL_ROLES)
            if bone_map.get(r, r) in index
        }
        moved = kinematic_parents(parents, named)
        order = _parent_first(moved)
        bones = [(*bones[b][:3], names[moved[b]] if moved[b] >= 0 else None, *bones[b][4:])
                 for b in order]  # fmt: skip
        names = tuple(b[0] for b in bones)
        index = {name: i for i, name in enumerate(names)}
        parents = np.array([index[b[3]] if b[3] else -1 for b in bones])
        heads = np.array([b[1] for b in bones], dtype=float)
        tails = np.array([b[2] for b in bones], dtype=float)
        if rest_orientations is not None:
            rest_q = np.array([rest_orientations[n] for n in names], dtype=float)
        else:
            z_hints = np.array([b[4] for b in bones], dtype=float)
            rest_q = quat.from_basis(tails - heads, z_hints)
        roles = {}
        for role in REQUIRED_ROLES + OPTIONAL_ROLES:
            name = bone_map.get(role, role)
            if name in index:
                roles[role] = index[name]
            elif role in REQUIRED_ROLES:
                raise CharacterError(
                    f"character: no bone for role {role!r} (looked for {name!r}); "
                    "map it in the Lucy tab (Bone Map) or with lucy bake --bone-map FILE.json"
                )
        lm_names = tuple(lm[0] for lm in landmarks)
        for lm in REQUIRED_LANDMARKS:
            if lm not in lm_names:
                raise CharacterError(f"character: landmark {lm!r} is missing")
        lm_bones = []
        for name, bone, _pos in landmarks:
            if bone not in index:
                raise CharacterError(f"character landmark {name!r}: unknown bone {bone!r}")
            lm_bones.append(index[bone])
        character = cls(
            bone_names=names,
            roles=roles,
            parents=parents,
            rest_heads=heads,
            rest_tails=tails,
            rest_orientations=rest_q,
            landmark_names=lm_names,
            landmark_bones=np.array(lm_bones, dtype=int),
            landmark_rest=np.array([lm[2] for lm in landmarks], dtype=float).reshape(-1, 3),
            frame=frame or CharacterFrame(),
            toe_tips={side: np.asarray(tip, float) for side, tip in (toe_tips or {}).items()},
        )
        character.validate()
        return character

    def validate(self) -> None:
        """Raise CharacterError if a limb bone has no length (metres)."""
        for side in "LR":
            for a, b in (("upper_arm", "forearm"), ("forearm", "hand"), ("thigh", "shin")):
                if self.length(f"{a}.{side}", f"{b}.{side}") < 1e-4:
                    raise CharacterError(f"character: {a}.{side} has no length")

    # ----------------------------------------------------------------------------------
    def head(self, role: str) -> np.ndarray:
        """Rest position (3,) of the head of the bone playing ``role``."""
        return self.rest_heads[self.roles[role]]

    def length(self, from_role: str, to_role: str) -> float:
        """Distance between two bones' rest heads (metres)."""
        return float(np.linalg.norm(self.head(to_role) - self.head(from_role)))

    def landmark(self, name: str) -> np.ndarray:
        """Rest position (3,) of a landmark."""
        try:
            return self.landmark_rest[self.landmark_names.index(name)]
        except ValueError:
            raise CharacterError(f"character: no landmark named {name!r}") from None

    def has_landmark(self, name: str) -> bool:
        return name in self.landmark_names

    @property
    def height(self) -> float:
        """Metres: the top of the head above the floor.

        From joint heads, never from a tail an importer made up (a glTF import gives the
        head bone a tail 21 m up): the highest of LM-head_top, the head bone's tail and
        the heads of the bones it carries (a head-top end bone, eyes, hair roots) that
        lies a plausible skull above the head bone's head (:data:`SKULL_RANGE` of that
        head's height); without one, the head bone's head plus :data:`SKULL_FRACTION` of
        its height."""
        head = self.roles["head"]
        base = float(self.rest_heads[head, 2])
        low, high = (base * (1.0 + fraction) for fraction in SKULL_RANGE)
        candidates = [float(self.rest_tails[head, 2])]
        candidates += [float(self.rest_heads[b, 2]) for b in self.descendants(head)]
        if self.has_landmark("LM-head_top"):
            candidates.append(float(self.landmark("LM-head_top")[2]))
        plausible = [z for z in candidates if low <= z <= high]
        return max(plausible) if plausible else base * (1.0 + SKULL_FRACTION)

    def pointing(self, bone: int) -> np.ndarray:
        """Unit rest direction (3,) of ``bone``: towards the mean of its children's heads
        (joint heads, where the limb really goes), else towards its own tail (an
        importer's tail may point anywhere, so only for a bone without children)."""
        head = self.rest_heads[bone]
        kids = [
            b
            for b in np.flatnonzero(self.parents == bone).tolist()
            if np.linalg.norm(self.rest_heads[b] - head) > 1e-6
        ]
        end = self.rest_heads[kids].mean(axis=0) if kids else self.rest_tails[bone]
        return quat.unit(end - head)

    def descendants(self, bone: int) -> list[int]:
        """Every bone below ``bone`` (indices; parents come before children)."""
        inside = {bone}
        for b, parent in enumerate(self.parents.tolist()):
            if parent in inside and b > bone:
                inside.add(b)
        inside.discard(bone)
        return sorted(inside)

    def upper_arm(self, side: str) -> float:
        return self.length(f"upper_arm.{side}", f"forearm.{side}")

    def forearm(self, side: str) -> float:
        return self.length(f"forearm.{side}", f"hand.{side}")

    def thigh(self, side: str) -> float:
        return self.length(f"thigh.{side}", f"shin.{side}")

    def shank(self, side: str) -> float:
        return self.length(f"shin.{side}", f"foot.{side}")

    @property
    def neck_base(self) -> np.ndarray:
        return self.head("neck")

    @property
    def waist(self) -> np.ndarray:
        """The waist point: midway between the hip joints (the thigh heads)."""
        return 0.5 * (self.head("thigh.L") + self.head("thigh.R"))

    @property
    def ankle_height(self) -> float:
        return float(0.5 * (self.head("foot.L")[2] + self.head("foot.R")[2]))

    def foot_points(self, side: str) -> np.ndarray:
        """Heel, sole centre and toe tip (3, 3) metres relative to the ankle, rest frame,
        all at the sole's height (LM-sole).

        The toe tip from the ball of the foot (the toe bone's head) and the toe bone's
        tail where that is a plausible toe (:data:`TOE_RANGE` of the ankle-to-ball run,
        within 45 degrees of it); without a toe bone, the foot's tail where plausible
        (:data:`FOOT_RANGE` of the leg's length ahead of the ankle). Where that tail is
        made up (a glTF import stands it straight up), the mesh's toe tip
        (:attr:`toe_tips`: where the shoe ends), as it is where it reaches farther
        forward than a toeless foot's tail (a foot bone ends at the ball); without
        one, :data:`TOE_FROM_BALL` of the ankle-to-ball run beyond the ball, or (no toe
        bone) :data:`TOE_FROM_SOLE` times the sole centre's run from the ankle. Tails
        only where they look like anatomy: importers make them up."""
        ankle = self.head(f"foot.{side}")
        sole = self.landmark(f"LM-sole.{side}") - ankle
        flat = np.array([1.0, 1.0, 0.0])
        ball = (self.head(f"toe.{side}") - ankle) * flat if f"toe.{side}" in self.roles else None
        shown = (self.toe_tips[side] - ankle) * flat if side in self.toe_tips else None
        if ball is not None and np.linalg.norm(ball) > 1e-3:
            toe = (self.rest_tails[self.roles[f"toe.{side}"]] - ankle) * flat
            if not _plausible_run(toe - ball, ball, TOE_RANGE, float(np.linalg.norm(ball))):
                toe = ball * (1.0 + TOE_FROM_BALL) if shown is None else shown
        else:
            toe = (self.rest_tails[self.roles[f"foot.{side}"]] - ankle) * flat
            leg = self.thigh(side) + self.shank(side)
            if not _plausible_run(toe, sole * flat, FOOT_RANGE, leg):
                toe = sole * flat * TOE_FROM_SOLE if shown is None else shown
            elif shown is not None and _forward(shown) > _forward(toe):
                # A foot bone without toes ends at the ball at most (Quaternius
                # exports: 9 cm short of the shoe's end); a swinging foot pitched
                # toe-down then puts the shoe through the floor. Where the mesh shows
                # the shoe going on, the shoe's end is the toe tip.
                toe = shown
        toe = np.array([toe[0], toe[1], sole[2]])
        heel = np.array([0.0, -0.3 * toe[1], sole[2]])
        return np.stack((heel, sole, toe))

    @classmethod
    def from_layout(cls, layout, bone_map: dict[str, str] | None = None) -> Character:
        """From a layout object with ``bones`` (``name, head, tail, parent, z_axis``) and
        ``landmarks`` (``name, bone, position``), such as ``rigs.lucy_layout.LUCY_LAYOUT``."""
        bones = [(b.name, b.head, b.tail, b.parent, b.z_axis) for b in layout.bones]
        landmarks = [(lm.name, lm.bone, lm.position) for lm in layout.landmarks]
        return cls.from_bones(bones, landmarks, bone_map=bone_map)
