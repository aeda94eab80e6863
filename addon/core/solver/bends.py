"""Which way each knee and elbow bends at rest, against the anatomical way.

A limb's rotation is the turn from its rest bones and *rest bend plane* onto the solved
bones and bend plane (:func:`..ik.limb_rotations`), so the rest plane decides which way
the mesh's knee or elbow faces: a knee 4.5 mm behind its hip-ankle line, an importer's
noise, set the plane backwards and turned the thigh and shin half a turn about
themselves. The anatomical way is the solver's own rule (:mod:`.options`): the knee goes
forward (:data:`~.options.KNEE_WHEN_HANGING`, so the foot points forward), the elbow
back and a little out (:data:`~.options.ELBOW_WHEN_HANGING`, the forearm closing
towards the front); each taken perpendicular to the rest limb's root-to-end axis (where
that axis lies along the direction, the solver's swing rule at that axis). A rest bend
is used only when it is big enough to mean something (at least :data:`MIN_REST_BEND_DEG`
at the joint) and within :data:`MAX_REST_BEND_DISAGREEMENT_DEG` of the anatomical
direction about the limb's axis; otherwise the anatomical plane replaces it.

:func:`rest_limb_bends` reports it per joint (a bake says "knee.L rest bend points
backwards: using the anatomical direction"; a map whose bends point the opposite way
has its sides or its facing wrong); :func:`bend_plane_normals` gives the plan the
normals both solve paths use. Character frame: metres, Z up, facing -Y, left +X; the
right side's rules are the left's mirrored in X.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Final

import numpy as np

from ....common import rotation_arrays as quat
from ..character import Character
from ..ik import swing_bend_direction
from .options import (
    ELBOW_REFERENCE_AXIS,
    ELBOW_WHEN_HANGING,
    KNEE_REFERENCE_AXIS,
    KNEE_WHEN_HANGING,
    SIDES,
)

MIN_REST_BEND_DEG: Final = 2.0
"""Degrees: a rest bend at the joint (the angle between the two bones) under this is
taken as straight, its plane as noise (a knee 4.5 mm off a 0.85 m leg bends 1.2 degrees;
Lucy's knees bend 3.4, her elbows 7.1)."""
MAX_REST_BEND_DISAGREEMENT_DEG: Final = 75.0
"""Degrees about the limb's axis between the rest bend and the anatomical direction up
to which the rest bend is trusted (a T-pose elbow bent straight back is 0 from it; one
pointing forward, or a knee pointing backwards, 180)."""
OPPOSITE_DEG: Final = 135.0
"""Degrees: a rest bend this far from the anatomical direction points the opposite way,
as a character read with its facing reversed makes it (a VRM 0.x import faces +Y; read
as facing -Y, its knees bend backwards and its sides are swapped with it)."""

LIMBS: Final = {
    "elbow": (("upper_arm", "forearm", "hand"), ELBOW_WHEN_HANGING, ELBOW_REFERENCE_AXIS),
    "knee": (("thigh", "shin", "foot"), KNEE_WHEN_HANGING, KNEE_REFERENCE_AXIS),
}
"""Joint kind -> ((upper, lower, end) bone roles, left-side direction when hanging, the
swing rule's reference axis)."""
JOINTS: Final = tuple(f"{kind}.{side}" for kind in LIMBS for side in SIDES)
"""The joints :func:`rest_limb_bends` reports, in order: elbow.L, elbow.R, knee.L, knee.R."""
_MIRROR: Final = np.array([[1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])
_ALONG_AXIS: Final = 0.3  # a direction whose part across the axis is shorter than this


class BendVerdict(StrEnum):
    """A rest bend against the anatomical direction."""

    AGREE = "agree"  # big enough and within the tolerance: the rest plane is used
    DISAGREE = "disagree"  # big enough, pointing elsewhere: the anatomical plane is used
    STRAIGHT = "straight"  # too small to trust: the anatomical plane is used


@dataclass(frozen=True)
class LimbBend:
    """One joint's rest bend (character frame, metres, degrees)."""

    joint: str
    """"elbow.L", "elbow.R", "knee.L" or "knee.R"."""
    verdict: BendVerdict
    angle_deg: float
    """Degrees (0 to 180) about the limb's root-to-end axis from the anatomical direction
    to the rest bend's; NaN for a limb exactly straight (no direction at all)."""
    bend_deg: float
    """The rest bend at the joint: degrees between the upper and the lower bone."""
    offset_m: float
    """Metres from the middle joint to the rest root-to-end line."""
    rest_direction: tuple[float, float, float]
    """Unit direction from the line to the middle joint (zeros when straight)."""
    anatomical_direction: tuple[float, float, float]
    """Unit anatomical bend direction, perpendicular to the rest root-to-end axis."""

    @property
    def uses_rest(self) -> bool:
        """Whether the solver bends this limb in its rest plane (else the anatomical one)."""
        return self.verdict is BendVerdict.AGREE

    @property
    def opposite(self) -> bool:
        """A real rest bend pointing the opposite way (over :data:`OPPOSITE_DEG`): the mark
        of a reversed facing (see :func:`facing_reversed`)."""
        return self.verdict is BendVerdict.DISAGREE and self.angle_deg > OPPOSITE_DEG

    def describe(self) -> str:
        """One line for a report, e.g. "knee.L rest bend points backwards (178 degrees
        from the anatomical direction, a 1.2 degree bend): using the anatomical
        direction"."""
        if np.isnan(self.angle_deg):
            return f"{self.joint} is straight at rest: using the anatomical direction"
        where = (
            f"{self.joint} rest bend points {_direction_words(self.rest_direction, self.joint)}"
            f" ({self.angle_deg:.0f} degrees from the anatomical direction, a"
            f" {self.bend_deg:.1f} degree bend)"
        )
        if self.verdict is BendVerdict.AGREE:
            return f"{where}: using the rest bend"
        if self.verdict is BendVerdict.STRAIGHT:
            return f"{where}, under {MIN_REST_BEND_DEG:g} degrees: using the anatomical direction"
        return f"{where}: using the anatomical direction"


def _direction_words(direction, joint: str) -> str:
    """The main axis of a character-frame direction in words (outwards/inwards by side)."""
    x, y, z = direction
    axis = int(np.argmax(np.abs([x, y, z])))
    if axis == 1:
        return "forwards" if y < 0 else "backwards"
    if axis == 2:
        return "up" if z > 0 else "down"
    outwards = (x > 0) == joint.endswith(".L")
    return "outwards" if outwards else "inwards"


@dataclass(frozen=True)
class _Bends:
    """One limb kind's rest bends, each (2, ...) for L, R."""

    axis: np.ndarray  # unit root-to-end
    rest: np.ndarray  # unit direction to the middle joint across the axis (or zeros)
    anatomical: np.ndarray  # unit anatomical direction across the axis
    offset: np.ndarray  # metres
    bend: np.ndarray  # radians at the joint
    angle: np.ndarray  # radians between rest and anatomical (NaN when exactly straight)
    verdicts: tuple[BendVerdict, BendVerdict]


def _across(vector: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return vector - np.sum(vector * axis, axis=-1, keepdims=True) * axis


def anatomical_bend_directions(kind: str, root: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Unit anatomical bend directions (2, 3) of the L and R limbs of ``kind`` ("elbow"
    or "knee") from ``root`` to ``end`` (2, 3) metres, character frame, each
    perpendicular to its root-to-end axis."""
    _bones, hanging, reference = LIMBS[kind]
    axis = quat.unit(end - root)
    wanted = _across(hanging * _MIRROR, axis)
    length = np.linalg.norm(wanted, axis=-1)
    if (length < _ALONG_AXIS).any():
        # The limb lies along the hanging direction: the swing rule at its axis.
        swung = swing_bend_direction(axis * _MIRROR, reference, hanging) * _MIRROR
        wanted = np.where((length < _ALONG_AXIS)[:, None], _across(swung, axis), wanted)
    return quat.unit(wanted)


def _limb_bends(kind: str, root: np.ndarray, middle: np.ndarray, end: np.ndarray) -> _Bends:
    axis = quat.unit(end - root)
    across = _across(middle - root, axis)
    offset = np.linalg.norm(across, axis=-1)
    rest = np.where((offset > 1e-12)[:, None], across / np.maximum(offset, 1e-12)[:, None], 0.0)
    anatomical = anatomical_bend_directions(kind, root, end)
    cosine = np.sum(quat.unit(middle - root) * quat.unit(end - middle), axis=-1)
    bend = np.arccos(np.clip(cosine, -1.0, 1.0))
    angle = np.arccos(np.clip(np.sum(rest * anatomical, axis=-1), -1.0, 1.0))
    angle = np.where(offset > 1e-12, angle, np.nan)
    verdicts = []
    for b, a in zip(bend.tolist(), angle.tolist(), strict=True):
        if not b >= np.radians(MIN_REST_BEND_DEG):
            verdicts.append(BendVerdict.STRAIGHT)
        elif a > np.radians(MAX_REST_BEND_DISAGREEMENT_DEG):
            verdicts.append(BendVerdict.DISAGREE)
        else:
            verdicts.append(BendVerdict.AGREE)
    return _Bends(axis, rest, anatomical, offset, bend, angle, (verdicts[0], verdicts[1]))


def _joints(c: Character, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    bones = LIMBS[kind][0]
    root, middle, end = (np.array([c.head(f"{bone}.{s}") for s in SIDES]) for bone in bones)
    return root, middle, end


def bend_plane_normals(
    kind: str, root: np.ndarray, middle: np.ndarray, end: np.ndarray
) -> np.ndarray:
    """The unit bend-plane normals (2, 3) the solver gives the L and R rest limbs of
    ``kind`` ("elbow" or "knee"), joints (2, 3) metres: the rest plane's
    ``cross(upper, lower)`` where the rest bend agrees with the anatomical direction,
    else ``cross(anatomical direction, axis)`` (the sense of :func:`..ik.two_bone_ik`'s
    normal)."""
    bends = _limb_bends(kind, root, middle, end)
    rest = np.cross(middle - root, end - middle)
    anatomical = np.cross(bends.anatomical, bends.axis)
    use_rest = np.array([v is BendVerdict.AGREE for v in bends.verdicts])
    return quat.unit(np.where(use_rest[:, None], rest, anatomical))


def rest_limb_bends(character: Character) -> tuple[LimbBend, ...]:
    """Each joint's rest bend against the anatomical direction, in :data:`JOINTS` order
    (elbow.L, elbow.R, knee.L, knee.R), from the character's rest joint heads."""
    out = []
    for kind in LIMBS:
        bends = _limb_bends(kind, *_joints(character, kind))
        for i, side in enumerate(SIDES):
            out.append(
                LimbBend(
                    joint=f"{kind}.{side}",
                    verdict=bends.verdicts[i],
                    angle_deg=float(np.degrees(bends.angle[i])),
                    bend_deg=float(np.degrees(bends.bend[i])),
                    offset_m=float(bends.offset[i]),
                    rest_direction=tuple(bends.rest[i].tolist()),
                    anatomical_direction=tuple(bends.anatomical[i].tolist()),
                )
            )
    return tuple(out)


def facing_reversed(bends: Sequence[LimbBend]) -> bool:
    """Whether the rest bends say the character faces the other way than its frame says
    (+Y, not -Y; and so its left and right swapped): at least two joints bend at rest
    (not :attr:`BendVerdict.STRAIGHT`), a knee among them (a rig made for IK bends its
    knees forward; an elbow's few millimetres say less), and every one of them points the
    opposite way (:attr:`LimbBend.opposite`). Evidence, not proof: a map or frame for
    which this holds should be checked against the other signs (toes, face) and turned
    or refused, with :meth:`LimbBend.describe` of each joint as the reason."""
    real = [b for b in bends if b.verdict is not BendVerdict.STRAIGHT]
    knee = any(b.joint.startswith("knee") for b in real)
    return len(real) >= 2 and knee and all(b.opposite for b in real)
