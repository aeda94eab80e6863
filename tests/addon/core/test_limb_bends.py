"""Knees and elbows bend the anatomical way, whatever millimetre of rest bend a rig has.

The solver places the knee in front of the hip-ankle line and the elbow behind the
shoulder-wrist line (its bend rules); what turns the *mesh* with them is the rest bend
plane each limb's rotation starts from. A knee 4.5 mm behind its hip-ankle line (a VRM's
or a glTF import's noise) used to set that plane backwards, so the thigh and shin turned
half a turn about themselves: the mesh's kneecap faced backwards in almost every frame.
Here characters with such rests are solved on real CMU captures and, in every frame that
bends, the direction the mesh's knee (or elbow point) faces is compared with the way the
joint bends. Characters in the character frame: Z up, facing -Y, left +X; metres.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.landmarks import place_landmarks
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.reference_pose import reference_pose
from lucy_live.addon.core.retarget import Retargeter
from lucy_live.addon.core.solver.bends import (
    BendVerdict,
    anatomical_bend_directions,
    facing_reversed,
    rest_limb_bends,
)
from lucy_live.addon.core.solver.plan import build_plan
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...conftest import mocap_clip_or_skip
from ...humanoids import humanoid

FORWARD = np.array([0.0, -1.0, 0.0])
BACK = -FORWARD
CLIPS = ("cmu_daz/16_15.bvh", "cmu_daz/14_32.bvh")  # a walk; hands on knees (squats)
KNEE_BEHIND_M = 0.0045
ELBOW_FORWARD_M = 0.006


def _on_line(root, middle, end):
    """The point of the root-end line nearest ``middle``."""
    axis = quat.unit(end - root)
    return root + np.dot(middle - root, axis) * axis


def _moved(heads, tails, old, new):
    """Every head and tail at ``old`` moved to ``new`` (a joint shared by two bones)."""
    for points in (heads, tails):
        at = np.linalg.norm(points - old, axis=1) < 1e-9
        points[at] = new


def humanoid_character(kind: str, pose: str, wrong_rest: bool) -> Character:
    """A synthetic humanoid (``tests/humanoids.py``) as a core character; ``wrong_rest``
    moves each knee 4.5 mm behind its hip-ankle line and each elbow 6 mm in front of its
    shoulder-wrist line (a rest bend the wrong way, too small to see)."""
    rig = humanoid(kind, pose)
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    heads, tails = rig.heads.copy(), rig.tails.copy()
    index = {name: i for i, name in enumerate(rig.names)}
    if wrong_rest:
        for side in "LR":
            for bones, away in (
                (("thigh", "shin", "foot"), KNEE_BEHIND_M * BACK),
                (("upper_arm", "forearm", "hand"), ELBOW_FORWARD_M * FORWARD),
            ):
                root, middle, end = (heads[index[found.bones[f"{b}.{side}"]]] for b in bones)
                _moved(heads, tails, middle.copy(), _on_line(root, middle, end) + away)
    placed = place_landmarks(rig.names, rig.parents, heads, tails, found.bones)
    bones = [
        (n, tuple(h), tuple(t), rig.names[p] if p >= 0 else None, tuple(z))
        for n, h, t, p, z in zip(rig.names, heads, tails, rig.parents, rig.z_hints, strict=True)
    ]
    landmarks = [(lm.name, lm.bone, lm.position) for lm in placed]
    return Character.from_bones(bones, landmarks, bone_map=dict(found.bones))


def lucy_wrong_rest() -> Character:
    """Lucy with her knees 4.5 mm behind and her elbows 6 mm in front of the line."""
    lucy = Character.from_layout(LUCY_LAYOUT)
    heads, tails = lucy.rest_heads.copy(), lucy.rest_tails.copy()
    for side in "LR":
        for bones, away in (
            (("thigh", "shin", "foot"), KNEE_BEHIND_M * BACK),
            (("upper_arm", "forearm", "hand"), ELBOW_FORWARD_M * FORWARD),
        ):
            root, middle, end = (lucy.head(f"{b}.{side}") for b in bones)
            _moved(heads, tails, middle.copy(), _on_line(root, middle, end) + away)
    return replace(lucy, rest_heads=heads, rest_tails=tails)


CHARACTERS = {
    "lucy": lambda: Character.from_layout(LUCY_LAYOUT),
    "lucy-wrong-rest": lucy_wrong_rest,
    "mixamo-T": lambda: humanoid_character("mixamo", "T", wrong_rest=False),
    "mixamo-T-wrong-rest": lambda: humanoid_character("mixamo", "T", wrong_rest=True),
    "vrm-A-wrong-rest": lambda: humanoid_character("vrm", "A", wrong_rest=True),
    "unreal-T-wrong-rest": lambda: humanoid_character("unreal", "T", wrong_rest=True),
}


def sim_profile() -> PerformerProfile:
    """The calibrated profile of a 1.70 m simulated performer."""
    return PerformerProfile.from_dict(
        open_performer("sim://walk_in_place?height=1.7").calibration()
    )


def _perpendicular(vector, axis):
    axis = quat.unit(axis)
    return vector - np.sum(vector * axis, axis=-1, keepdims=True) * axis


def anatomical_fractions(character: Character, clip: str) -> dict[str, float]:
    """Per joint (knee.L ... elbow.R), the fraction of the clip's bending frames (over 10
    degrees at the joint) that bend the anatomical way: the direction the mesh's front of
    the knee (back of the elbow) faces, carried from rest by the lower bone's rotation,
    is the way the joint bends; for knees the joint is also in front of the hip-ankle
    line in the pelvis's facing frame."""
    performer = open_performer(f"bvh://{mocap_clip_or_skip(clip)}")
    times = np.arange(0.0, performer.duration_s, 1 / 30)
    profile = PerformerProfile.from_dict(performer.calibration())
    reference = reference_pose(character)
    pose = Retargeter(profile, reference.character).solve(performer.sample(times))
    rotations = reference.to_rest(pose.rotations)  # from the rig's own rest
    heads = pose.bone_heads()
    facing = quat.rotate(rotations[:, character.roles["hips"]], FORWARD)
    out = {}
    for joint, bones, faces in (
        ("knee", ("thigh", "shin", "foot"), FORWARD),
        ("elbow", ("upper_arm", "forearm", "hand"), BACK),
    ):
        for side in "LR":
            root, middle, end = (heads[:, character.roles[f"{b}.{side}"]] for b in bones)
            lower = character.roles[f"{bones[1]}.{side}"]
            rest_axis = character.rest_heads[character.roles[f"{bones[2]}.{side}"]]
            rest_axis = rest_axis - character.rest_heads[lower]
            mesh = quat.rotate(rotations[:, lower], quat.unit(_perpendicular(faces, rest_axis)))
            bend = _perpendicular(middle - root, end - root)
            cosine = np.sum(quat.unit(middle - root) * quat.unit(end - middle), axis=-1)
            bending = cosine < np.cos(np.radians(10.0))
            good = np.sum(bend * mesh, axis=-1) > 0
            if joint == "knee":
                good &= np.sum(bend * facing, axis=-1) > 0
            assert bending.sum() > 20, (joint, side, int(bending.sum()))
            out[f"{joint}.{side}"] = float(good[bending].mean())
    return out


@pytest.mark.parametrize("clip", CLIPS)
@pytest.mark.parametrize("name", CHARACTERS)
def test_knees_and_elbows_bend_the_anatomical_way_on_a_real_capture(name, clip):
    fractions = anatomical_fractions(CHARACTERS[name](), clip)
    assert min(fractions.values()) > 0.95, fractions


def test_lucys_rest_bends_agree_with_anatomy_and_are_used_as_they_are():
    lucy = Character.from_layout(LUCY_LAYOUT)
    bends = rest_limb_bends(lucy)
    assert [b.joint for b in bends] == ["elbow.L", "elbow.R", "knee.L", "knee.R"]
    for bend in bends:
        assert bend.verdict is BendVerdict.AGREE and bend.uses_rest, bend
        assert bend.angle_deg < 5.0 and bend.bend_deg > 3.0
    # Her plan's bend planes are her rest planes, exactly as before the rule.
    plan = build_plan(sim_profile(), lucy)
    for limb in (plan.rest_limbs.arm, plan.rest_limbs.leg):
        expected = quat.unit(np.cross(limb.middle - limb.root, limb.end - limb.middle))
        np.testing.assert_array_equal(limb.normal, expected)


def test_a_rest_bend_the_wrong_way_is_reported_and_replaced_by_the_anatomical_one():
    character = humanoid_character("mixamo", "T", wrong_rest=True)
    by_joint = {b.joint: b for b in rest_limb_bends(character)}
    for side in "LR":
        knee, elbow = by_joint[f"knee.{side}"], by_joint[f"elbow.{side}"]
        # 4.5 mm on a 0.85 m leg: a 1.2 degree bend, too small to trust, and backwards.
        assert knee.verdict is BendVerdict.STRAIGHT and not knee.uses_rest
        assert knee.angle_deg > 170.0 and knee.bend_deg == pytest.approx(1.2, abs=0.1)
        assert knee.offset_m == pytest.approx(KNEE_BEHIND_M, abs=1e-4)
        assert "points backwards" in knee.describe()
        assert knee.describe().endswith("using the anatomical direction")
        assert elbow.verdict is BendVerdict.DISAGREE and elbow.opposite
        assert "points forwards" in elbow.describe()
        # T-pose arms: the anatomical elbow points straight back, the knee forward.
        np.testing.assert_allclose(elbow.anatomical_direction, [0.0, 1.0, 0.0], atol=0.01)
        np.testing.assert_allclose(knee.anatomical_direction, [0.0, -1.0, 0.0], atol=0.02)


def test_a_character_facing_the_other_way_has_every_bend_opposite():
    # What a map gets with its facing reversed (and so its sides swapped): Lucy turned
    # half a turn about Z, her bones keeping their roles.
    lucy = Character.from_layout(LUCY_LAYOUT)
    turn = np.array([-1.0, -1.0, 1.0])
    turned = replace(lucy, rest_heads=lucy.rest_heads * turn, rest_tails=lucy.rest_tails * turn)
    bends = rest_limb_bends(turned)
    assert all(b.opposite and not b.uses_rest for b in bends), [b.describe() for b in bends]
    assert facing_reversed(bends)
    assert not facing_reversed(rest_limb_bends(lucy))
    # Knees 4.5 mm back (straight: no evidence) and elbows 6 mm forwards: noise, not a
    # reversed facing; nor is one joint the right way among opposite ones.
    assert not facing_reversed(rest_limb_bends(humanoid_character("mixamo", "T", True)))
    assert not facing_reversed([*bends[:1], *rest_limb_bends(lucy)[1:2], *bends[2:]])
    assert not facing_reversed(rest_limb_bends(humanoid_character("vrm", "A", wrong_rest=False)))


def test_a_straight_limb_takes_the_anatomical_plane():
    lucy = Character.from_layout(LUCY_LAYOUT)
    heads, tails = lucy.rest_heads.copy(), lucy.rest_tails.copy()
    for side in "LR":
        root, middle, end = (lucy.head(f"{b}.{side}") for b in ("thigh", "shin", "foot"))
        _moved(heads, tails, middle.copy(), _on_line(root, middle, end))
    straight = replace(lucy, rest_heads=heads, rest_tails=tails)
    knees = [b for b in rest_limb_bends(straight) if b.joint.startswith("knee")]
    for knee in knees:
        assert knee.verdict is BendVerdict.STRAIGHT and np.isnan(knee.angle_deg)
        assert (
            knee.describe() == f"{knee.joint} is straight at rest: using the anatomical direction"
        )
    leg = build_plan(sim_profile(), straight).rest_limbs.leg
    # The knee forward: cross(forward, down) is +X, the sense of cross(thigh, shin).
    np.testing.assert_allclose(leg.normal, [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], atol=1e-3)


def test_an_arm_resting_along_the_hanging_direction_still_gets_a_direction():
    root = np.array([[0.2, 0.0, 1.4], [-0.2, 0.0, 1.4]])
    end = root + np.array([[0.0, 0.5, 0.0], [0.0, 0.5, 0.0]])  # straight back
    directions = anatomical_bend_directions("elbow", root, end)
    assert np.isfinite(directions).all()
    np.testing.assert_allclose(np.linalg.norm(directions, axis=-1), 1.0)
    np.testing.assert_allclose(directions[:, 1], 0.0, atol=1e-9)  # across the arm
    assert directions[0, 0] == pytest.approx(-directions[1, 0])  # mirrored
