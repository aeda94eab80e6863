"""The character's height and feet come from joint heads, never from tails an importer
made up (a glTF import gives a head bone a tail 21 m up and leg tails 41 m below the
floor). Metres, character frame (Z up, facing -Y)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lucy_live.addon.core.character import SKULL_FRACTION, Character
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

from .test_limb_bends import humanoid_character


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def _with_tails(character: Character, tails: dict[str, tuple[float, float, float]]):
    out = character.rest_tails.copy()
    for role, tail in tails.items():
        out[character.roles[role]] = tail
    return replace(character, rest_tails=out)


def _without_landmark(character: Character, name: str) -> Character:
    keep = [i for i, n in enumerate(character.landmark_names) if n != name]
    return replace(
        character,
        landmark_names=tuple(character.landmark_names[i] for i in keep),
        landmark_bones=character.landmark_bones[keep],
        landmark_rest=character.landmark_rest[keep],
    )


def test_lucys_height_and_feet_are_what_her_layout_says(lucy):
    assert lucy.height == pytest.approx(1.05, abs=1e-12)
    for side in "LR":
        np.testing.assert_allclose(
            lucy.foot_points(side),
            [[0.0, 0.0375, -0.04022813], [0.0, -0.045, -0.04022813], [0.0, -0.125, -0.04022813]],
            atol=1e-6,
        )


def test_a_head_tail_21_m_up_leaves_the_height_to_the_joints_below_it():
    # HeadTop_End's head at 1.75 m, its tail and so the placed LM-head_top at 1.80 m.
    rig = humanoid_character("mixamo", "T", wrong_rest=False)
    assert rig.height == pytest.approx(1.80)
    # A made-up head tail (and the landmark placed from it, dropped): the end bone's head.
    made_up = _with_tails(rig, {"head": (0.0, -0.01, 21.0)})
    made_up = _without_landmark(made_up, "LM-head_top")
    assert made_up.height == pytest.approx(1.75)
    # And with nothing above the head's own head but a made-up tail and landmark: a skull.
    bare = _with_tails(Character.from_layout(LUCY_LAYOUT), {"head": (0.0, 0.0, 21.0)})
    at = bare.landmark_names.index("LM-head_top")
    landmarks = bare.landmark_rest.copy()
    landmarks[at] = (0.0, 0.0, 11.0)
    bare = replace(bare, landmark_rest=landmarks)
    assert bare.height == pytest.approx(bare.head("head")[2] * (1.0 + SKULL_FRACTION))
    assert 0.9 * 1.05 < bare.height < 1.1 * 1.05


def test_toe_tails_41_m_below_the_floor_leave_the_foot_to_the_ball(lucy):
    made_up = _with_tails(lucy, {"toe.L": (0.07, -0.2, -41.0), "toe.R": (-0.07, 0.5, -41.0)})
    for side in "LR":
        points = made_up.foot_points(side)
        ankle, ball = lucy.head(f"foot.{side}"), lucy.head(f"toe.{side}")
        run = (ball - ankle)[:2]
        np.testing.assert_allclose(points[2, :2], run * 1.45, atol=1e-9)
        assert points[2, 2] == pytest.approx(lucy.foot_points(side)[2, 2])  # the sole's height
        assert points[0, 1] > 0 > points[2, 1]  # heel behind, toe in front


def test_a_toe_tip_from_the_mesh_wins_over_a_made_up_toe_tail(lucy):
    """A glTF import's toe tails go straight up: the bones alone put the toe tip 45% of
    the ball's run beyond the ball, short of a stylised character's shoe (Godette's
    ends at twice the ball's run). Where the mesh shows the shoe's end, that is the
    toe tip the sole is kept above the floor with."""
    up = {f"toe.{s}": tuple(lucy.head(f"toe.{s}") + np.array([0.0, 0.0, 0.08])) for s in "LR"}
    made_up = _with_tails(lucy, up)
    tips = {s: lucy.head(f"foot.{s}") + 2.0 * (lucy.head(f"toe.{s}") - lucy.head(f"foot.{s}"))
            for s in "LR"}  # fmt: skip
    meshed = replace(made_up, toe_tips=tips)
    for side in "LR":
        ankle, ball = lucy.head(f"foot.{side}"), lucy.head(f"toe.{side}")
        np.testing.assert_allclose(made_up.foot_points(side)[2, :2], 1.45 * (ball - ankle)[:2])
        points = meshed.foot_points(side)
        np.testing.assert_allclose(points[2, :2], 2.0 * (ball - ankle)[:2], atol=1e-9)
        assert points[2, 2] == pytest.approx(lucy.foot_points(side)[2, 2])  # the sole's height
        assert points[0, 1] > 0 > points[2, 1]  # heel behind, toe in front
    # A plausible toe tail (Lucy's own) is anatomy already: the mesh does not move it.
    np.testing.assert_array_equal(
        replace(lucy, toe_tips=tips).foot_points("L"), lucy.foot_points("L")
    )


def test_a_foot_without_toes_takes_its_tail_only_where_it_is_a_foot(lucy):
    toeless = replace(lucy, roles={r: b for r, b in lucy.roles.items() if not r.startswith("toe")})
    # The foot's own tail (the ball) is a foot: used as it is.
    np.testing.assert_allclose(
        toeless.foot_points("L")[2, :2],
        (lucy.rest_tails[lucy.roles["foot.L"]] - lucy.head("foot.L"))[:2],
    )
    made_up = _with_tails(toeless, {"foot.L": (0.07, 0.0, -41.0), "foot.R": (-3.0, 0.0, 0.0)})
    for side in "LR":
        sole = made_up.landmark(f"LM-sole.{side}") - made_up.head(f"foot.{side}")
        np.testing.assert_allclose(made_up.foot_points(side)[2, :2], 2.5 * sole[:2], atol=1e-9)


def test_a_toeless_foot_reaches_where_the_mesh_shows_the_shoe_end(lucy):
    """A foot bone without toes ends at the ball at most (the Quaternius Adventurer's
    ends 9 cm short of the shoe): where the mesh shows the shoe going farther forward,
    the toe tip is the shoe's end; a mesh tip short of the tail leaves the tail."""
    toeless = replace(lucy, roles={r: b for r, b in lucy.roles.items() if not r.startswith("toe")})
    tail_run = {
        s: (lucy.rest_tails[lucy.roles[f"foot.{s}"]] - lucy.head(f"foot.{s}")) for s in "LR"
    }
    far = {s: lucy.head(f"foot.{s}") + 1.5 * tail_run[s] for s in "LR"}
    near = {s: lucy.head(f"foot.{s}") + 0.5 * tail_run[s] for s in "LR"}
    for side in "LR":
        sole_z = toeless.foot_points(side)[2, 2]
        longer = replace(toeless, toe_tips=far).foot_points(side)
        np.testing.assert_allclose(longer[2, :2], 1.5 * tail_run[side][:2], atol=1e-9)
        assert longer[2, 2] == pytest.approx(sole_z)
        np.testing.assert_allclose(
            replace(toeless, toe_tips=near).foot_points(side), toeless.foot_points(side)
        )


def test_made_up_hand_and_finger_tails_do_not_turn_a_finger_bend_round(lucy):
    from lucy_live.addon.core.solver.plan import build_plan

    from .test_limb_bends import sim_profile

    tails = lucy.rest_tails.copy()
    for b in range(len(lucy.bone_names)):
        has_children = bool((lucy.parents == b).any())
        name = lucy.bone_names[b]
        if has_children and any(f in name for f in ("thumb", "f_", "hand")):
            tails[b] = lucy.rest_heads[b] - 20.0 * (lucy.rest_tails[b] - lucy.rest_heads[b])
    made_up = replace(lucy, rest_tails=tails)
    hand = lucy.roles["hand.L"]
    np.testing.assert_allclose(made_up.pointing(hand), lucy.pointing(hand))
    profile = sim_profile()
    expected = build_plan(profile, lucy).curl_to_angle
    np.testing.assert_array_equal(build_plan(profile, made_up).curl_to_angle, expected)
