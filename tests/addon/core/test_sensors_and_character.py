"""Sensor frames (shape checks, gap filling) and the character description."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character, CharacterError
from lucy_live.addon.core.sensors import HoldLastValid
from lucy_live.bridge.performers import open_performer
from lucy_live.common.body import SensorSamples
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT
from lucy_live.rigs.lucy_proportions import LUCY


def test_shapes_are_checked_with_the_expected_form():
    s = open_performer("sim://clap").sample(np.arange(3) / 60)
    frames = SensorSamples.coerce(s)
    assert len(frames) == 3

    class Bad:
        positions = np.zeros((3, 6, 3))

    with pytest.raises(ValueError, match=r"positions must be \(N, 7, 3\) metres"):
        SensorSamples.coerce(Bad())


def test_gaps_hold_the_last_valid_reading_across_calls():
    s = open_performer("sim://clap?dropout=0.3&seed=1").sample(np.arange(200) / 60)
    frames = SensorSamples.coerce(s)
    hold = HoldLastValid(np.zeros((7, 3)))
    positions, orientations = hold(frames)
    assert np.isfinite(positions).all() and np.isfinite(orientations).all()
    i = np.argwhere(~frames.valid[1:, 0])[0, 0] + 1
    last = max(k for k in range(i) if frames.valid[k, 0])
    np.testing.assert_array_equal(positions[i, 0], frames.positions[last, 0])


def test_lucy_from_her_layout():
    lucy = Character.from_layout(LUCY_LAYOUT)
    assert lucy.upper_arm("L") == pytest.approx(LUCY.upper_arm.value, abs=1e-9)
    assert lucy.forearm("R") == pytest.approx(LUCY.forearm.value, abs=1e-9)
    assert lucy.thigh("L") == pytest.approx(LUCY.thigh.value, abs=1e-9)
    assert lucy.shank("L") == pytest.approx(LUCY.shank.value, abs=1e-9)
    assert lucy.height == pytest.approx(LUCY.stature.value)
    assert lucy.ankle_height == pytest.approx(LUCY.ankle_height.value, abs=1e-3)
    np.testing.assert_allclose(lucy.waist, [0, 0, LUCY.hip_height.value])
    heel, sole, toe = lucy.foot_points("L")
    assert heel[1] > 0 > toe[1] and sole[2] == pytest.approx(-LUCY.ankle_height.value, abs=1e-3)


def test_missing_roles_and_landmarks_are_named():
    bones = [(b.name, b.head, b.tail, b.parent, b.z_axis) for b in LUCY_LAYOUT.bones]
    landmarks = [(lm.name, lm.bone, lm.position) for lm in LUCY_LAYOUT.landmarks]
    with pytest.raises(CharacterError, match="no bone for role 'neck'"):
        renamed = [
            ("nek" if b[0] == "neck" else b[0], *b[1:3], "nek" if b[3] == "neck" else b[3], b[4])
            for b in bones
        ]
        Character.from_bones(renamed, landmarks)
    with pytest.raises(CharacterError, match=r"landmark 'LM-palm\.L' is missing"):
        Character.from_bones(bones, [lm for lm in landmarks if lm[0] != "LM-palm.L"])
    renamed = [
        (
            "Spine2" if b[0] == "chest" else b[0],
            *b[1:3],
            "Spine2" if b[3] == "chest" else b[3],
            b[4],
        )
        for b in bones
    ]
    lm = [(n, "Spine2" if bone == "chest" else bone, p) for n, bone, p in landmarks]
    mapped = Character.from_bones(renamed, lm, bone_map={"chest": "Spine2"})
    assert mapped.bone_names[mapped.roles["chest"]] == "Spine2"


def test_before_any_valid_reading_the_reference_pose_stands_in(tmp_path):
    from lucy_live.addon.core.profile import PerformerProfile
    from lucy_live.addon.core.retarget import Retargeter

    performer = open_performer("sim://clap?seed=3")
    profile = PerformerProfile.from_dict(performer.calibration())
    s = performer.sample(np.arange(5) / 60)
    valid = np.zeros((5, 7), bool)
    blind = SensorSamples(
        s.times_s, np.full_like(s.positions, np.nan), s.orientations, valid, s.strain
    )
    lucy = Character.from_layout(LUCY_LAYOUT)
    pose = Retargeter(profile, lucy).solve(blind)
    # No reading yet: Lucy stands in her rest pose (segments at their reference).
    heads = pose.bone_heads()
    np.testing.assert_allclose(heads[:, lucy.roles["hips"]], [lucy.head("hips")] * 5, atol=2e-3)
    np.testing.assert_allclose(heads[:, lucy.roles["head"]], [lucy.head("head")] * 5, atol=5e-3)
