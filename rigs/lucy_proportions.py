"""Lucy's body proportions: the one place every rig dimension comes from.

Each value is a :class:`Measure` carrying its number, unit and source, so that the rig
can be regenerated when better measurements arrive and so that a reader can tell a
measurement from an estimate. Lengths are joint centre to joint centre, in metres.
Sources are abbreviated as in ``../shared/design/LUCY.md``:

- McHenry 1991, Am. J. Phys. Anthropol. 85:149-158 (stature);
- Johanson et al. 1982, AJPA 57:403-451 (femur);
- Jungers 1982, Nature 297:676 (humerofemoral index);
- Rak 1991 (pelvic inlet);
- Winter, Biomechanics and Motor Control of Human Movement (modern segment ratios).

Values marked ``estimate=True`` are not measured on A.L. 288-1 (the skeleton is about
40 % complete) but chosen to be consistent with the measured ones.

This module is plain Python (no bpy, no numpy) so the core, the tests and the rig
builder can all read it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Final


@dataclass(frozen=True)
class Measure:
    """One body dimension: ``value`` in ``unit``, with where it comes from."""

    value: float
    unit: str
    source: str
    estimate: bool = False


@dataclass(frozen=True)
class LucyProportions:
    """Segment lengths and widths of Lucy (A.L. 288-1) for the rig, metres."""

    stature: Measure = Measure(1.05, "m", "McHenry 1991")
    head_chin_to_vertex: Measure = Measure(0.17, "m", "estimate, LUCY.md", estimate=True)
    shoulder_height: Measure = Measure(0.85, "m", "derived: hip height + trunk")
    trunk_hip_to_shoulder: Measure = Measure(0.30, "m", "derived, LUCY.md")
    shoulder_width: Measure = Measure(
        0.25, "m", "estimate: funnel-shaped thorax, LUCY.md", estimate=True
    )
    hip_width: Measure = Measure(0.24, "m", "estimate: flared iliac blades", estimate=True)
    hip_joint_spacing: Measure = Measure(0.14, "m", "estimate, LUCY.md", estimate=True)
    upper_arm: Measure = Measure(0.230, "m", "humerus about 0.237 m (Jungers 1982, HF index 85)")
    forearm: Measure = Measure(0.205, "m", "ulna about 0.219 m (ulna/humerus 92.5 %)")
    hand: Measure = Measure(0.12, "m", "estimate, LUCY.md", estimate=True)
    thigh: Measure = Measure(0.257, "m", "femur 0.280 m (Johanson et al. 1982)")
    shank: Measure = Measure(0.25, "m", "estimate: human-like crural index", estimate=True)
    ankle_height: Measure = Measure(0.04, "m", "estimate, LUCY.md", estimate=True)
    foot_length: Measure = Measure(0.16, "m", "estimate, LUCY.md", estimate=True)
    hip_height: Measure = Measure(0.547, "m", "lower limb about 0.525 m + ankle, LUCY.md")
    pelvic_inlet_width: Measure = Measure(0.132, "m", "Rak 1991")
    pelvic_inlet_depth: Measure = Measure(0.075, "m", "Rak 1991")

    def as_dict(self) -> dict[str, float]:
        """Every dimension by name, as plain floats in its unit (metres)."""
        return {f.name: getattr(self, f.name).value for f in fields(self)}


LUCY: Final = LucyProportions()
"""The proportions the shipped rig is built from."""


@dataclass(frozen=True)
class RigLayoutChoices:
    """Shape choices of the rig that are not body measurements, metres or radians.

    They keep the neutral standing pose natural and give Blender's IK a bend direction:
    a perfectly straight limb in the rest pose leaves the IK solver nothing to choose the
    bend plane from.
    """

    neck_base_height: float = 0.84  # base of the neck (C7/T1), just below shoulder height
    neck_length: float = 0.065  # C7 to the skull base (occipital condyles)
    pelvis_length: float = 0.11  # hip-joint line to the top of the sacrum (L5/S1)
    lumbar_length: float = 0.105  # L5 to T12
    elbow_rest_bend: float = 0.12  # radians: forearm slightly forward of the upper arm
    knee_rest_bend: float = 0.06  # radians: knee slightly forward of hip and ankle
    arm_hang_spread: float = 0.05  # radians: upper arm away from the body, sideways
    palm_length: float = 0.055  # wrist to knuckles; fingers make the rest of ``hand``
    heel_behind_ankle: float = 0.035  # the foot's length behind the ankle joint
    ball_of_foot_from_toe_tip: float = 0.045  # toe length (ball of the foot to the tip)


LAYOUT: Final = RigLayoutChoices()
