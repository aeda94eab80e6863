"""The character as plain arrays: rest skeleton, segment lengths, offsets, landmarks.

Built from any armature's rest pose (bone heads, tails and rest orientations in armature
space, metres) and its landmarks; the Blender adapter ``addon/blender/character.py``
extracts these from an armature, the tests build them from ``rigs.lucy_layout``. Bones are
found by *role* (Lucy's bone names); ``bone_map`` renames roles to the armature's names.

Frames: armature space, Blender axes (Z up, the character faces -Y, its left is +X), the
floor at Z = 0. Rest orientations are Blender bone matrices (local Y along the bone) as
quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np

from ...common import rotation_arrays as quat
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


class CharacterError(ValueError):
    """A character description that cannot be used; the message names the bone/role."""


@dataclass(frozen=True)
class Character:
    """A character's rest pose and the measures the retargeter needs (metres)."""

    bone_names: tuple[str, ...]  # armature bone names, parents before children
    roles: dict[str, int]  # role -> bone index
    parents: np.ndarray  # (B,) parent index, -1 for none
    rest_heads: np.ndarray  # (B, 3)
    rest_tails: np.ndarray  # (B, 3)
    rest_orientations: np.ndarray  # (B, 4) bone matrices as (w, x, y, z)
    landmark_names: tuple[str, ...]
    landmark_bones: np.ndarray  # (L,) bone index
    landmark_rest: np.ndarray  # (L, 3)
    # How the armature's own space maps to this description's frame (identity for Lucy).
    frame: CharacterFrame = field(default_factory=CharacterFrame)

    # ----------------------------------------------------------------------------------
    @classmethod
    def from_bones(
        cls,
        bones: list[tuple[str, tuple, tuple, str | None, tuple]],
        landmarks: list[tuple[str, str, tuple]],
        bone_map: dict[str, str] | None = None,
        rest_orientations: dict[str, np.ndarray] | None = None,
        frame: CharacterFrame | None = None,
    ) -> Character:
        """From ``bones`` = [(name, head, tail, parent, z_axis)] in parent-first order and
        ``landmarks`` = [(name, bone, position)] (metres, armature space).

        ``bone_map`` maps role -> bone name (identity by default); ``rest_orientations``
        gives exact bone matrices as quaternions (e.g. from Blender's ``matrix_local``);
        otherwise they are built from head, tail and the ``z_axis`` roll hint. Positions
        and orientations are already in the character frame; ``frame`` records how the
        armature's space maps to it (see :mod:`.character_frame`).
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
        """Top of the head (highest rest point of the head bone or LM-head_top)."""
        top = self.rest_tails[self.roles["head"], 2]
        if self.has_landmark("LM-head_top"):
            top = max(top, self.landmark("LM-head_top")[2])
        return float(top)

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
        """Heel, sole centre and toe tip (3, 3) relative to the ankle, rest frame."""
        ankle = self.head(f"foot.{side}")
        sole = self.landmark(f"LM-sole.{side}") - ankle
        if f"toe.{side}" in self.roles:
            toe = self.rest_tails[self.roles[f"toe.{side}"]] - ankle
        else:
            toe = self.rest_tails[self.roles[f"foot.{side}"]] - ankle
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
