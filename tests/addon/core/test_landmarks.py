"""Landmarks placed from the mapped bones (and a mesh surface)."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core import bone_map as bm
from lucy_live.addon.core.landmarks import LANDMARK_NAMES, place_landmarks, surface_point, toe_tip
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from ...humanoids import humanoid


def test_lucys_landmarks_are_found_again_from_her_bones():
    names = [b.name for b in LUCY_LAYOUT.bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent] if b.parent else -1 for b in LUCY_LAYOUT.bones]
    heads = np.array([b.head for b in LUCY_LAYOUT.bones])
    tails = np.array([b.tail for b in LUCY_LAYOUT.bones])
    roles = {r: r for r in bm.ROLES}
    placed = place_landmarks(names, parents, heads, tails, roles)
    assert [lm.name for lm in placed] == list(LANDMARK_NAMES)
    for lm in placed:
        hand_placed = LUCY_LAYOUT.landmark(lm.name)
        assert lm.bone == hand_placed.bone, lm.name
        # within 2 cm of the hand-placed ones on a 1.05 m character
        assert np.linalg.norm(np.subtract(lm.position, hand_placed.position)) < 0.02, lm.name


@pytest.mark.parametrize("pose", ["T", "A"])
def test_palms_face_down_in_a_t_pose_and_soles_are_on_the_floor(pose):
    rig = humanoid("mixamo", pose)
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    placed = {
        lm.name: lm
        for lm in place_landmarks(rig.names, rig.parents, rig.heads, rig.tails, found.bones)
    }
    hand = {s: rig.heads[rig.names.index(found.bones[f"hand.{s}"])] for s in "LR"}
    for s, sign in (("L", 1), ("R", -1)):
        palm = np.array(placed[f"LM-palm.{s}"].position)
        below = hand[s][2] - palm[2]
        assert below > 0.01  # the palm side is down (T) or down and in (A)
        assert sign * (palm[0] - hand[s][0]) > 0  # along the hand, out from the wrist
        assert placed[f"LM-sole.{s}"].position[2] == 0.0
        assert placed[f"LM-palm.{s}"].bone == found.bones[f"hand.{s}"]
    assert placed["LM-head_top"].position[2] == pytest.approx(1.80, abs=0.01)
    assert placed["LM-face"].position[1] < -0.05  # in front of the head


def test_a_mesh_surface_moves_a_landmark_onto_it():
    origin = np.array([0.0, 0.0, 1.0])
    estimate = surface_point(None, origin, [0, -1.0, 0], 0.1, 0.02)
    np.testing.assert_allclose(estimate, [0, -0.1, 1.0])
    # a wall of vertices at y = -0.13 (and one far off the line, ignored)
    wall = np.array([[x, -0.13, 1.0 + z] for x in (-0.01, 0.01) for z in (-0.01, 0.01)])
    wall = np.vstack([wall, [[0.5, -0.2, 1.0]]])
    np.testing.assert_allclose(surface_point(wall, origin, [0, -1.0, 0], 0.1, 0.02)[1], -0.13)
    # nothing near the line: the estimate stands
    np.testing.assert_allclose(surface_point(wall[-1:], origin, [0, -1.0, 0], 0.1, 0.02), estimate)


def _shoe(x: float, heel_y: float, tip_y: float) -> np.ndarray:
    """A box of vertices (metres, facing -Y): a shoe from the heel to the toe tip, 5 cm
    high, 8 cm wide, on the floor."""
    return np.array(
        [[x + dx, y, z] for dx in (-0.04, 0.0, 0.04) for y in (heel_y, tip_y) for z in (0.0, 0.05)]
    )


def test_the_toe_tip_is_where_the_shoe_ends_ahead_of_the_ball():
    # Godette's proportions: ankle 6.4 cm up, the ball 7.3 cm ahead of it, and the shoe
    # 16 cm ahead: twice the ball's run, far beyond what the bones alone suggest.
    ankle, ball = np.array([0.16, -0.01, 0.064]), np.array([0.16, -0.08, 0.021])
    feet = np.vstack([_shoe(0.16, 0.05, -0.17), _shoe(-0.16, 0.05, -0.30)])
    head = np.array([[0.0, -0.05, 1.5]])
    tip = toe_tip(np.vstack([feet, head]), ankle, ball, 1.5)
    np.testing.assert_allclose(tip, [0.16, -0.17, 0.021], atol=1e-9)  # not the other shoe
    # No toe bone: ahead of the ankle, forward.
    np.testing.assert_allclose(toe_tip(feet, ankle, None, 1.5), [0.16, -0.17, 0.064], atol=1e-9)
    # Without a mesh, or with nothing ahead of the ball, the skeleton has to tell.
    assert toe_tip(None, ankle, ball, 1.5) is None
    assert toe_tip(head, ankle, ball, 1.5) is None


def test_a_missing_role_is_named():
    rig = humanoid("vrm")
    found = bm.detect_bone_map(rig.names, rig.parents, rig.heads, rig.tails).bone_map
    roles = dict(found.bones)
    del roles["chest"]
    with pytest.raises(KeyError, match="role 'chest' has no bone"):
        place_landmarks(rig.names, rig.parents, rig.heads, rig.tails, roles)
