"""What an animator may tune in the solver, and the fixed rules it follows.

Units: metres, seconds, Hz; directions in the body frame (Blender axes, the character
faces -Y, its left is +X).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..feet import FloorOptions
from ..filters import OneEuroParams
from ..fingers import StrainMap
from ..ik import DEFAULT_SOFTNESS

DOWN = np.array([0.0, 0.0, -1.0])
UP = np.array([0.0, 0.0, 1.0])
FORWARD = np.array([0.0, -1.0, 0.0])
SIDES = ("L", "R")

# Elbow and knee direction rules (body frame; left side, the right is mirrored in X).
# The singular limb direction (-reference axis) is where the limb cannot go.
ELBOW_REFERENCE_AXIS = np.array([0.5, -0.7, 0.5])  # singular: into the body, behind
ELBOW_WHEN_HANGING = np.array([0.25, 0.97, 0.0])  # back and a little out
# Elbows also sink under gravity: a constant downward pull, too weak to cancel the swing
# direction anywhere more than 30 degrees from the singular direction (checked in tests).
ELBOW_DOWN_BIAS = 0.5
KNEE_REFERENCE_AXIS = np.array([0.0, -0.3, -1.0])  # singular: the foot up behind the head
KNEE_WHEN_HANGING = np.array([0.0, -1.0, 0.0])  # forward

# Landmarks a palm can touch (the other palm is handled separately).
TOUCH_LANDMARKS = (
    "LM-face",
    "LM-chin",
    "LM-head_top",
    "LM-chest",
    "LM-shoulder.L",
    "LM-shoulder.R",
    "LM-hip.L",
    "LM-hip.R",
    "LM-knee.L",
    "LM-knee.R",
)


@dataclass(frozen=True)
class RetargetOptions:
    """Everything an animator may tune (metres, seconds, Hz)."""

    softness: float = DEFAULT_SOFTNESS
    # Palm-to-landmark distance (performer metres) under which a touch is refined: an
    # absolute value, or None for ``contact_radius_fraction`` of the performer's height
    # (0.12 m for a 1.70 m performer), resolved once by :meth:`for_performer`.
    contact_radius: float | None = None
    contact_radius_fraction: float = 0.12 / 1.70
    refine_contacts: bool = True
    # A touch pulls the palm fully to the character's landmark while the performer's palm
    # is within this fraction of ``contact_radius`` of its own (fading out to the radius);
    # 0: the pull fades from the landmark itself, so a hand resting 4 cm from its hip joint
    # was pulled only 78% of the way (1.0-1.4 cm off on CMU 14_29). 0.5: the largest of
    # 0, 0.2 ... 0.7 whose worst palm acceleration on the tune clips of
    # docs/retarget-quality.md stays within 5% of 0's (0.6: +10%, 0.7: +26% on 14_29), chosen
    # on them before the score clips were run.
    contact_full_within: float = 0.5
    # The hip and knee joints are touch anchors beside the surface landmarks (issue 10:
    # a wrist resting near the performer's hip joint is placed as near Lucy's, scaled).
    # False: a touch goes to the surface landmarks alone (docs/retarget-quality.md
    # measures both ways on the tune clips).
    touch_joint_anchors: bool = True
    # Keep the palms (and their wrists) out of the character's body volumes (pelvis,
    # ribcage, thighs: ``Character.body_volumes``, from its mesh), touches included; a
    # character without a mesh has none and nothing changes. Touches used to be spared
    # (the push faded with the touch's pull) while the volumes were plain cylinders: one
    # as wide as Lucy's iliac crests held her hip joints. With volumes that follow the
    # mesh's profile, pushing touches too was chosen on the tune clip 14_29 (hand on hip:
    # 2.7 -> 0.1 cm inside the pelvis at its contacts, joint gap 0.5 -> 0.7 cm).
    keep_out_of_body: bool = True
    position_filter: OneEuroParams | None = field(default_factory=OneEuroParams)
    twist_filter: OneEuroParams | None = field(
        default_factory=lambda: OneEuroParams(min_cutoff_hz=0.3, beta=2.0)
    )
    # The position filter's beta (Hz per m/s of the performer's points) holds for a
    # performer of this stature and scales inversely with theirs (None: absolute).
    filter_reference_height: float | None = 1.70
    floor: FloorOptions = field(default_factory=FloorOptions)
    plant_feet: bool = True
    # Lower the hips (never by more than this fraction of the leg's length) so a foot on
    # the floor stays within the leg's exact reach: a planted foot whose target is out of
    # reach would otherwise be dragged along by the stretched leg. 0 switches it off.
    # 0.15: the smallest cap beyond which the planted ankles' slide stops falling on the
    # CMU clips the quality bench does not score (14_14, 14_07, 13_14, 14_05, 14_17 walking;
    # their table in docs/retarget-quality.md), chosen before scoring 131_01 and 16_15.
    reach_drop_fraction: float = 0.15
    strain_map: StrainMap = field(default_factory=StrainMap.seed_default)

    def for_performer(self, height: float) -> RetargetOptions:
        """These options with every size-relative threshold resolved for a performer of
        stature ``height`` (metres): ``contact_radius`` becomes metres, the floor's
        performer-side thresholds scale with the stature (:meth:`FloorOptions.for_performer`)
        and so does the position filter's speed term: a performer twice the size moving the
        same way is filtered the same way."""
        radius = self.contact_radius
        if radius is None:
            radius = float(self.contact_radius_fraction * height)
        position_filter = self.position_filter
        if position_filter is not None and self.filter_reference_height is not None:
            beta = position_filter.beta * self.filter_reference_height / float(height)
            position_filter = replace(position_filter, beta=beta)
        return replace(
            self,
            contact_radius=radius,
            floor=self.floor.for_performer(height),
            position_filter=position_filter,
            filter_reference_height=None,
        )
