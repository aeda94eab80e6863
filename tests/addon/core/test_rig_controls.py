"""Control sets: which controls of a rig are keyed, and which way auto resolves."""

from __future__ import annotations

from lucy_live.addon.core.methods import DriveTarget
from lucy_live.addon.core.rig_controls import (
    DEFORM,
    IK_CONSTRAINTS,
    LUCY,
    RIGIFY,
    IKConstraint,
    Switch,
    controls_for,
    ik_constraint_controls,
    resolve_target,
    rigify_controls,
)

ROLES = {
    "upper_arm.L": "arm_l",
    "forearm.L": "elbow_l",
    "hand.L": "wrist_l",
    "upper_arm.R": "arm_r",
    "forearm.R": "elbow_r",
    "hand.R": "wrist_r",
    "thigh.L": "leg_l",
    "shin.L": "knee_l",
    "foot.L": "ankle_l",
    "thigh.R": "leg_r",
    "shin.R": "knee_r",
    "foot.R": "ankle_r",
}
PARENTS = {
    "arm_l": "spine",
    "elbow_l": "arm_l",
    "wrist_l": "elbow_l",
    "arm_r": "spine",
    "elbow_r": "arm_r",
    "wrist_r": "elbow_r",
    "leg_l": "pelvis",
    "knee_l": "leg_l",
    "ankle_l": "knee_l",
    "leg_r": "pelvis",
    "knee_r": "leg_r",
    "ankle_r": "knee_r",
    "spine": "pelvis",
    "pelvis": None,
}


def _constraints(poles=True):
    return [
        IKConstraint(lower, "IK", f"{lower}_target", f"{lower}_pole" if poles else "", 2)
        for lower in ("elbow_l", "elbow_r", "knee_l", "knee_r")
    ]


def test_a_rigs_own_ik_constraints_make_its_control_set():
    controls = ik_constraint_controls(_constraints(), ROLES, PARENTS)
    assert controls.kind == IK_CONSTRAINTS and controls.has_ik
    assert [(f.control, f.bone) for f in controls.ik] == [
        ("elbow_l_target", "wrist_l"),
        ("elbow_r_target", "wrist_r"),
        ("knee_l_target", "ankle_l"),
        ("knee_r_target", "ankle_r"),
    ]
    assert controls.poles == (
        (0, "elbow_l_pole"),
        (1, "elbow_r_pole"),
        (2, "knee_l_pole"),
        (3, "knee_r_pole"),
    )
    assert controls.solved_by_ik == {
        "arm_l",
        "elbow_l",
        "arm_r",
        "elbow_r",
        "leg_l",
        "knee_l",
        "leg_r",
        "knee_r",
    }
    assert controls.switches[0] == Switch("elbow_l", constraint="IK", ik=1.0, fk=0.0)
    assert controls.switches[0].data_path == 'pose.bones["elbow_l"].constraints["IK"].influence'
    assert resolve_target(controls, "auto") is DriveTarget.IK


def test_own_ik_without_poles_or_a_limb_resolves_auto_to_fk_and_says_why():
    controls = ik_constraint_controls(_constraints(poles=False), ROLES, PARENTS)
    assert not controls.has_ik and "a pole on elbow_l's IK" in controls.missing_ik
    assert resolve_target(controls, "auto") is DriveTarget.FK
    three = ik_constraint_controls(_constraints()[:3], ROLES, PARENTS)
    assert "an IK constraint on the leg.R" in three.missing_ik
    assert ik_constraint_controls([], ROLES, PARENTS) is None
    muted = [IKConstraint("elbow_l", "IK", "t", "p", 2, active=False)]
    assert ik_constraint_controls(muted, ROLES, PARENTS) is None


def _rigify_names():
    names = ["root", "torso", "hips", "chest", "neck", "head", "upper_arm_parent.L"]
    names += ["MCH-forearm_ik.L", "DEF-upper_arm.L"]
    names += [f"spine_fk{s}" for s in ("", ".001", ".002", ".003")]
    names += [f"DEF-spine{s}" for s in ("", ".001", ".002", ".003", ".004", ".006")]
    for side in "LR":
        for part in ("upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe", "shoulder"):
            names += [f"DEF-{part}.{side}", f"{part}_fk.{side}"]
        names += [f"{c}.{side}" for c in ("hand_ik", "foot_ik", "toe_ik", "shoulder")]
        names += [f"{c}.{side}" for c in ("upper_arm_ik_target", "thigh_ik_target")]
        names += [f"{c}.{side}" for c in ("upper_arm_parent", "thigh_parent")]
    return names


def test_rigify_keys_its_controls_never_its_def_bones():
    names = _rigify_names()
    controls = controls_for(names, {}, {}, [], "ik_fk")
    assert controls.kind == RIGIFY and controls.has_ik and not controls.keys_deform
    fk = {f.control: f.bone for f in controls.fk}
    assert fk["upper_arm_fk.L"] == "DEF-upper_arm.L" and fk["toe_fk.R"] == "DEF-toe.R"
    assert fk["torso"] == "DEF-spine" and fk["head"] == "DEF-spine.006"
    ik = {f.control: f.bone for f in controls.ik}
    assert ik["hand_ik.L"] == "DEF-hand.L" and ik["foot_ik.R"] == "DEF-foot.R"
    assert "upper_arm_fk.L" not in ik
    assert dict(controls.poles)[3] == "thigh_ik_target.R"
    ik_fk = [s for s in controls.switches if s.prop == "IK_FK"]
    assert {s.bone for s in ik_fk} == {
        f"{p}_parent.{s}" for p in ("upper_arm", "thigh") for s in "LR"
    }
    assert all(s.value("ik") == 0.0 and s.value("fk") == 1.0 for s in ik_fk)
    assert not any(n.startswith("DEF-") for n in controls.keyed_controls("ik"))
    assert resolve_target(controls, "auto") is DriveTarget.IK
    without_poles = rigify_controls([n for n in names if "ik_target" not in n])
    assert "upper_arm_ik_target.L" in without_poles.missing_ik
    assert resolve_target(without_poles, "auto") is DriveTarget.FK


def test_lucy_and_plain_rigs():
    lucy = controls_for(
        [
            "hand_ik.L",
            "hand_ik.R",
            "foot_ik.L",
            "foot_ik.R",
            "elbow_pole.L",
            "elbow_pole.R",
            "knee_pole.L",
            "knee_pole.R",
            "torso",
        ],
        {},
        {},
        [],
        "ik_fk",
    )
    assert lucy.kind == LUCY and [s.bone for s in lucy.switches][:2] == ["hand_ik.L", "hand_ik.R"]
    plain = controls_for(list(PARENTS), ROLES, PARENTS, [], "ik_fk")
    assert plain.kind == DEFORM and resolve_target(plain, "auto") is DriveTarget.FK
    assert resolve_target(plain, "fk") is DriveTarget.FK
