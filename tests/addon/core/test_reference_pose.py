"""T- and A-pose characters are solved in the performer's reference pose."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.landmarks import place_landmarks
from lucy_live.addon.core.reference_pose import HANGING, reference_pose
from lucy_live.addon.core.retarget import CharacterPose
from lucy_live.common import rotation_arrays as quat
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...humanoids import humanoid


def _character(pose: str) -> Character:
    rig = humanoid("vrm", pose)
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    placed = place_landmarks(rig.names, rig.parents, rig.heads, rig.tails, found.bones)
    bones = [
        (n, tuple(h), tuple(t), rig.names[p] if p >= 0 else None, tuple(z))
        for n, h, t, p, z in zip(
            rig.names, rig.heads, rig.tails, rig.parents, rig.z_hints, strict=True
        )
    ]
    landmarks = [(lm.name, lm.bone, lm.position) for lm in placed]
    return Character.from_bones(bones, landmarks, bone_map=dict(found.bones))


def test_lucy_already_stands_in_it():
    lucy = Character.from_layout(LUCY_LAYOUT)
    reference = reference_pose(lucy)
    assert not reference.turned
    np.testing.assert_array_equal(reference.character.rest_heads, lucy.rest_heads)


@pytest.mark.parametrize("pose", ["T", "A"])
def test_arms_hang_and_the_rest_pose_no_longer_matters(pose):
    character = _character(pose)
    reference = reference_pose(character)
    assert reference.turned
    turned = reference.character
    for side, sign in (("L", 1.0), ("R", -1.0)):
        reach = turned.head(f"hand.{side}") - turned.head(f"upper_arm.{side}")
        np.testing.assert_allclose(quat.unit(reach), HANGING * [sign, 1, 1], atol=1e-9)
        # the palm now faces the thigh (it faced the floor, or down and in)
        palm = turned.landmark(f"LM-palm.{side}") - turned.head(f"hand.{side}")
        assert -sign * palm[0] > 0.005
    # T-pose and A-pose rigs become the same character (to a fraction of a millimetre)
    other = reference_pose(_character("A" if pose == "T" else "T")).character
    np.testing.assert_allclose(other.rest_heads, turned.rest_heads, atol=5e-4)
    np.testing.assert_allclose(other.landmark_rest, turned.landmark_rest, atol=5e-4)
    # lengths, legs and spine untouched
    assert turned.upper_arm("L") == pytest.approx(character.upper_arm("L"))
    np.testing.assert_array_equal(turned.head("thigh.R"), character.head("thigh.R"))


def test_changes_taken_back_to_the_rest_give_the_same_bones():
    character = _character("T")
    reference = reference_pose(character)
    rng = np.random.default_rng(3)
    n, b = 5, len(character.bone_names)
    deltas = quat.normalise(rng.normal(size=(n, b, 4)))
    hips = rng.normal(size=(n, 3))
    solved = CharacterPose(
        reference.character, deltas, hips, np.zeros((n, 4, 3)), np.zeros((n, 4, 3)), None
    )
    on_rest = CharacterPose(
        character, reference.to_rest(deltas), hips, np.zeros((n, 4, 3)), None, None
    )
    np.testing.assert_allclose(on_rest.bone_heads(), solved.bone_heads(), atol=1e-9)
    # the bones' world orientations agree too
    q_solved = quat.multiply(deltas, reference.character.rest_orientations)
    q_rest = quat.multiply(reference.to_rest(deltas), character.rest_orientations)
    angles = quat.angle_between(q_solved, q_rest)
    assert np.degrees(angles).max() < 1e-6
