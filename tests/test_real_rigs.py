"""The production-rigs measures (tests/real_rigs.py) on hand-made poses: each reads a
backwards knee, a reversed elbow, a sliding planted foot, a gap at a clap and a mesh
through the floor as the failure it is, so the acceptance suite's numbers can fail."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from . import real_rigs as rr

N = 20
H = 1.5


def _pose(knee_forward=0.03, elbow_back=0.03, slide=0.0, gap=0.0, move=0.01):
    """A character facing -Y (left at +X): joint heads (N, 3) per role."""
    h = {}
    for side, x in (("L", 0.1), ("R", -0.1)):
        h[f"thigh.{side}"] = np.tile([x, 0.0, 0.9], (N, 1))
        h[f"shin.{side}"] = np.tile([x, -knee_forward, 0.5], (N, 1))
        foot = np.tile([x, 0.0, 0.08], (N, 1))
        foot[:, 1] += slide * np.arange(N)
        h[f"foot.{side}"] = foot
        h[f"upper_arm.{side}"] = np.tile([2 * x, 0.0, 1.4], (N, 1))
        h[f"forearm.{side}"] = np.tile([1.25 * x, elbow_back, 1.25], (N, 1))
        h[f"hand.{side}"] = np.tile([x / 2, 0.0, 1.1], (N, 1))
        palm = np.tile([np.sign(x) * gap / 2, -0.25, 1.1], (N, 1))
        palm[:, 2] += move * np.arange(N)  # both palms rise together
        h[f"palm.{side}"] = palm
    return h


def _truth(claps=True):
    body = _pose()
    joints = {"head": np.tile([0.0, 0.0, 1.6], (N, 1)), "ankle.L": body["foot.L"]}
    names = ("shoulder", "elbow", "wrist", "hip")
    roles = ("upper_arm", "forearm", "hand", "thigh")
    for side in "LR":
        for name, role in zip(names, roles, strict=True):
            joints[f"{name}.{side}"] = body[f"{role}.{side}"]
    contacts = {"LM-palm.L~LM-palm.R": np.full(N, claps)}
    contacts |= {f"foot.{s}~floor": np.ones(N, bool) for s in "LR"}
    return SimpleNamespace(joints=joints, contacts=contacts)


def _measure(heads, mesh_low=0.0):
    samples = {"heads": heads, "mesh_low": np.full(N, mesh_low), "has_mesh": True}
    return rr.measure(samples, _truth(), floor=0.0, height=H)


def test_a_character_that_follows_anatomy_meets_every_goal():
    result = _measure(_pose())
    for criterion in rr.GOALS:
        assert rr.passes(criterion, result[criterion]), (criterion, result[criterion])


@pytest.mark.parametrize(
    ("change", "criterion", "value"),
    [
        ({"knee_forward": -0.05}, "knees_forward", 0.0),
        ({"elbow_back": -0.05}, "elbows_agree", 0.0),
        ({"slide": 0.03}, "foot_slide", 0.02),
        ({"gap": 0.15}, "clap_gap", 0.1),
        ({"move": 0.0}, "palm_travel", 0.0),
    ],
)
def test_each_measure_reads_its_failure(change, criterion, value):
    result = _measure(_pose(**change))
    assert result[criterion] == pytest.approx(value, abs=1e-9)
    assert not rr.passes(criterion, result[criterion])


def test_a_mesh_through_the_floor_is_read_and_no_mesh_is_not_applicable():
    assert _measure(_pose(), mesh_low=-0.03)["mesh_below_floor"] == pytest.approx(0.03)
    samples = {"heads": _pose(), "mesh_low": np.full(N, np.nan), "has_mesh": False}
    result = rr.measure(samples, _truth(), floor=0.0, height=H)
    assert result["mesh_below_floor"] is None
    assert rr.passes("mesh_below_floor", None) is None


def test_rigify_keys_count_only_when_every_keyed_bone_is_a_control():
    rigify, godette = rr.RIGS["rigify_generated"], rr.RIGS["godette_vrm0"]
    assert rr.keyed_on_controls(rigify, {"upper_arm_fk.L", "torso"}) is True
    assert rr.keyed_on_controls(rigify, {"upper_arm_fk.L", "DEF-thigh.L"}) is False
    assert rr.keyed_on_controls(rigify, {"torso"}) is False
    assert rr.keyed_on_controls(rigify, set()) is False
    assert rr.keyed_on_controls(godette, {"thigh.l_Armature"}) is None
