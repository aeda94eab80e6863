"""Bone-name mappings per rig kind: plain typed data, one module per kind.

Each module defines ``NAMES``, a :class:`RigNames`: for every role of
:mod:`..character` (``hips``, ``upper_arm.L`` ...) the bone names that rig kind uses for
it, most likely first (a kind with variants, such as the Unreal mannequin's UE4 and UE5
spines, lists both). :mod:`..bone_map` scores every kind against an armature's names and
keeps the best. Names are compared after dropping a namespace prefix (``mixamorig1:``,
``Armature|``) and ignoring case, so the data lists the plain names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

FINGERS: Final = ("thumb", "f_index", "f_middle", "f_ring", "f_pinky")


@dataclass(frozen=True)
class RigNames:
    """One rig kind's names: ``bones`` maps role -> candidate bone names (best first)."""

    kind: str
    description: str
    source: str
    bones: Mapping[str, tuple[str, ...]]


def sided(templates: Mapping[str, str | tuple[str, ...]], left: str, right: str):
    """Role -> names for both sides from templates with ``{s}`` for the side token, e.g.
    ``{"hand": "{s}Hand"}`` with ``left="Left"`` gives ``hand.L -> ("LeftHand",)``."""
    out: dict[str, tuple[str, ...]] = {}
    for role, names in templates.items():
        names = (names,) if isinstance(names, str) else names
        for side, token in (("L", left), ("R", right)):
            out[f"{role}.{side}"] = tuple(n.format(s=token) for n in names)
    return out


def fingers(templates: Mapping[str, str], left: str, right: str, joints=(1, 2, 3)):
    """Finger roles (``f_index.01.L`` ...) from templates per finger with ``{s}`` (side)
    and ``{i}`` (joint number as the rig counts it, ``joints[k]`` for role joint k+1)."""
    out: dict[str, tuple[str, ...]] = {}
    for finger, template in templates.items():
        for k, joint in enumerate(joints):
            for side, token in (("L", left), ("R", right)):
                out[f"{finger}.{k + 1:02d}.{side}"] = (template.format(s=token, i=joint),)
    return out
