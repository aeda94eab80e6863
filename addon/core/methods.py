"""How a character is driven: the retargeting method and what is keyed (or posed) live.

``str``-valued enums whose values are the strings stored in ``.blend`` settings, written
into a baked action's ``lucy_bake`` JSON and typed as ``lucy bake``/``lucy live`` flags:
a member equals its string (``RetargetMethod.TABLES == "tables"``), so old settings,
JSON and flags keep working. Plain Python: no numpy, no Blender.
"""

from __future__ import annotations

from enum import StrEnum


class RetargetMethod(StrEnum):
    """How the performer's pose becomes the character's."""

    TABLES = "tables"  # by meaning, through the correspondence tables (contacts kept)
    NAIVE = "naive"  # the performer's joint angles copied (the baseline)


class DriveTarget(StrEnum):
    """What the solved pose is written into."""

    AUTO = "auto"  # the rig's own IK controls where it has them, else FK
    IK = "ik"  # the IK controls: hand and foot targets, poles, torso (what an animator edits)
    FK = "fk"  # every bone's rotation

    @property
    def ik_fk_switch(self) -> float:
        """The value of each limb's IK/FK switch property for this target (1 = IK, 0 = FK):
        an FK drive switches Lucy's limb constraints off. AUTO is resolved before a rig is
        driven (:func:`.rig_controls.resolve_target`)."""
        return 1.0 if self is DriveTarget.IK else 0.0


def choices(kind: type[StrEnum]) -> str:
    """The values of ``kind`` as an error message lists them: ``'tables' or 'naive'``."""
    return " or ".join(repr(member.value) for member in kind)
