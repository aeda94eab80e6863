"""The retargeter against the issue's bounds, on simulated performers of three sizes.

Performers of 1.55, 1.70 and 1.90 m with different limb ratios do the scripted motions;
the character is Lucy (from ``rigs.lucy_layout``). The naive baseline is computed beside
the table method and must be clearly worse where the bounds are about meaning.
"""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body import SensorSamples
from lucy_live.quality import metrics
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

PERFORMERS = {
    "1.55": "height=1.55&arm=1.08&leg=0.95&shoulders=0.95",
    "1.70": "height=1.70",
    "1.90": "height=1.90&arm=0.93&leg=1.05&shoulders=1.05",
}
CONTACT_MOTIONS = ("clap", "hands_to_face", "hands_on_head", "hands_on_knees", "hands_on_hips")
OTHER_MOTIONS = ("arms_spread", "arms_overhead", "calisthenics", "walk_in_place", "step", "turn")


@pytest.fixture(scope="module")
def lucy():
    return Character.from_layout(LUCY_LAYOUT)


def run(motion: str, size: str, lucy, method=Retargeter, extra: str = "", cycles: float = 1.0):
    seed = "" if "seed=" in extra else "&seed=7"
    performer = open_performer(f"sim://{motion}?{PERFORMERS[size]}{seed}{extra}")
    times = np.arange(0, performer.period_s * cycles, 1 / performer.rate_hz)
    profile = PerformerProfile.from_dict(performer.calibration())
    pose = method(profile, lucy).solve(performer.sample(times))
    return pose, performer.ground_truth(times), performer


@pytest.fixture(scope="module")
def solved(lucy):
    out = {}
    for motion in CONTACT_MOTIONS + OTHER_MOTIONS:
        for size in PERFORMERS:
            out[motion, size] = run(motion, size, lucy)
    return out


@pytest.mark.parametrize("size", PERFORMERS)
@pytest.mark.parametrize("motion", CONTACT_MOTIONS)
def test_contact_error_under_2_cm_and_naive_beside_it(motion, size, solved, lucy):
    pose, truth, _ = solved[motion, size]
    hand_contacts = {k: v for k, v in truth.contacts.items() if "floor" not in k}
    errors = metrics.contact_errors(pose, hand_contacts)
    assert errors, "the motion has contact frames"
    naive_pose, _, _ = run(motion, size, lucy, NaiveRetargeter)
    naive = metrics.contact_errors(naive_pose, hand_contacts)
    for name, error in errors.items():
        assert error < 0.02, f"{name}: {error * 100:.2f} cm"
        assert naive[name] > 2 * error + 0.01, f"naive {name}: {naive[name] * 100:.2f} cm"


@pytest.mark.parametrize("motion", (*CONTACT_MOTIONS, "arms_spread", "arms_overhead", "turn"))
def test_cross_performer_spread_under_2_cm_rms(motion, solved):
    spread = metrics.cross_performer_spread([solved[motion, size][0] for size in PERFORMERS])
    assert spread < 0.02, f"{spread * 100:.2f} cm"


@pytest.mark.parametrize("size", PERFORMERS)
@pytest.mark.parametrize("motion", ("walk_in_place", "step", "turn", "calisthenics"))
def test_planted_feet_do_not_slide_or_sink(motion, size, solved):
    pose, truth, _ = solved[motion, size]
    planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
    assert planted.any()
    assert metrics.foot_slide(pose, planted) < 0.005
    assert metrics.lowest_foot_point(pose) > -1e-4


def test_no_foot_below_the_floor_in_any_motion(solved):
    lowest = min(metrics.lowest_foot_point(pose) for pose, _, _ in solved.values())
    assert lowest > -1e-4


def test_lifted_feet_leave_the_floor_and_come_back(solved):
    pose, truth, _ = solved["walk_in_place", "1.70"]
    soles = pose.landmarks(("LM-sole.L",))["LM-sole.L"]
    lifted = ~truth.contacts["foot.L~floor"]
    assert soles[lifted, 2].max() > 0.05  # Lucy lifts her knee too
    # Release is smooth: no horizontal jump of the sole between frames.
    assert np.linalg.norm(np.diff(soles[:, :2], axis=0), axis=-1).max() < 0.02


@pytest.mark.parametrize("size", ("1.55", "1.90"))
@pytest.mark.parametrize("seed", (3, 8))
def test_turning_on_the_spot_does_not_drift_the_palms(size, seed, lucy):
    """A full turn holding a pose, +-2 degrees of noise on the neck sensor: the palms stay
    within 1 cm of their place relative to the chest. Measured from the start of the turn
    (0.2 s): the very first frame has only its own noisy neck reading to go by."""
    extra = f"&neck_noise_deg=2&seed={seed}"
    pose, truth, _ = run("turn", size, lucy, extra=extra)
    turning = truth.times_s >= 0.2
    drift = metrics.turning_drift(pose, turning)
    assert drift < 0.01, f"{drift * 100:.2f} cm"
    naive_pose, _, _ = run("turn", size, lucy, NaiveRetargeter, extra=extra)
    assert metrics.turning_drift(naive_pose, turning) > drift


def test_no_flips_and_no_nan_in_any_motion(solved):
    for (motion, size), (pose, _, _) in solved.items():
        assert np.isfinite(pose.rotations).all(), (motion, size)
        assert np.isfinite(pose.bone_heads()).all(), (motion, size)
        assert metrics.largest_bend_jump(pose, "arm") < np.radians(20), (motion, size)
        assert metrics.largest_bend_jump(pose, "leg") < np.radians(20), (motion, size)


def test_targets_far_out_of_reach_stay_continuous(lucy):
    """Hands swept 3 m away, round a circle in front of the performer and then round one
    at shoulder height (out, front, across, up, down): straight arms, no NaN, no flip.

    The one direction the elbow rule cannot follow smoothly is a hand pulled behind the
    back towards the other side (``-ELBOW_REFERENCE_AXIS``), which a body cannot reach."""
    performer = open_performer("sim://arms_spread?height=1.7&seed=1&noise=0")
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(0, 4, 1 / 60)
    s = performer.sample(np.zeros_like(times))
    positions = s.positions.copy()
    angle = 2 * np.pi * times / 4
    half = len(times) // 2
    for i, sign in ((3, 1.0), (4, -1.0)):
        a = 2 * angle[:half]
        positions[:half, i] = np.stack((sign * 3 * np.cos(a), -1 + 0 * a, 1.3 + 3 * np.sin(a)), -1)
        # Then round the body at shoulder height, but only over the front half.
        b = np.pi * (angle[half:] - angle[half]) / np.pi
        positions[half:, i] = np.stack((sign * 3 * np.cos(b), -3 * np.sin(b), 1.3 + 0 * b), -1)
    frames = SensorSamples(times, positions, s.orientations, s.valid, s.strain)
    pose = Retargeter(profile, lucy).solve(frames)
    assert np.isfinite(pose.bone_heads()).all()
    assert metrics.largest_bend_jump(pose, "arm") < np.radians(10)
    heads = pose.bone_heads()
    r = lucy.roles
    reach = np.linalg.norm(heads[:, r["hand.L"]] - heads[:, r["upper_arm.L"]], axis=-1)
    full = lucy.upper_arm("L") + lucy.forearm("L")
    assert np.all(reach > 0.98 * full) and np.all(reach <= full + 1e-9)


def test_live_frame_by_frame_equals_the_whole_take(lucy):
    performer = open_performer("sim://walk_in_place?height=1.8&seed=3")
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(0, 1.5, 1 / 60)
    samples = performer.sample(times)
    whole = Retargeter(profile, lucy).solve(samples)
    live = Retargeter(profile, lucy)
    frames = SensorSamples.coerce(samples)
    one_by_one = []
    for i in range(len(times)):
        frame = SensorSamples(
            frames.times_s[i : i + 1],
            frames.positions[i : i + 1],
            frames.orientations[i : i + 1],
            frames.valid[i : i + 1],
            frames.strain[i : i + 1],
        )
        one_by_one.append(live.solve(frame).rotations)
    np.testing.assert_allclose(np.concatenate(one_by_one), whole.rotations, atol=1e-9)


def test_sensor_dropouts_are_bridged(lucy):
    pose, _, _ = run("clap", "1.70", lucy, extra="&dropout=0.15")
    assert np.isfinite(pose.rotations).all()
    clean, _, _ = run("clap", "1.70", lucy)
    palms = metrics.chest_relative(pose) - metrics.chest_relative(clean)
    assert np.sqrt(np.mean(np.sum(palms**2, -1))) < 0.02


def test_root_moves_by_the_leg_length_ratio(solved, lucy):
    pose, truth, performer = solved["step", "1.90"]
    performer_travel = truth.joints["waist"][:, 1].min() - truth.joints["waist"][0, 1]
    lucy_travel = pose.hips_position[:, 1].min() - pose.hips_position[0, 1]
    leg_ratio = (lucy.thigh("L") + lucy.shank("L")) / (performer.dims.thigh + performer.dims.shank)
    assert lucy_travel == pytest.approx(performer_travel * leg_ratio, rel=0.03)


def test_local_rotations_rebuild_the_world_rotations(solved, lucy):
    pose, _, _ = solved["hands_on_knees", "1.70"]
    local = pose.local_rotations()
    rest = lucy.rest_orientations
    rebuilt = np.zeros_like(pose.rotations)
    for b, parent in enumerate(lucy.parents):
        parent_delta = rebuilt[:, parent] if parent >= 0 else quat.IDENTITY
        world_local = quat.multiply(quat.multiply(rest[b], local[:, b]), quat.conjugate(rest[b]))
        rebuilt[:, b] = quat.multiply(parent_delta, world_local)
    angle = quat.angle_between(rebuilt, pose.rotations)
    assert np.degrees(angle).max() < 1e-6


def test_fingers_curl_with_strain_and_the_jaw_opens(solved, lucy):
    pose, truth, _ = solved["arms_spread", "1.70"]
    curl = truth.joints["finger_curl"][:, 1]  # index.L
    local = pose.local_rotations()
    bend = quat.angle(local[:, lucy.roles["f_index.02.L"]])
    assert np.corrcoef(curl, bend)[0, 1] > 0.99
    heads = pose.bone_heads()
    landmarks = pose.landmarks(("LM-chin", "LM-face"))
    gap = np.linalg.norm(landmarks["LM-chin"] - landmarks["LM-face"], axis=-1)
    mouth = truth.joints["mouth_open"]
    assert np.corrcoef(mouth, gap)[0, 1] > 0.95  # the chin drops as the mouth opens
    del heads


def test_a_row_captured_from_the_performer_maps_its_pose_onto_the_landmark(lucy):
    """One click: the performer holds a hand where they want Lucy's chin; the captured
    row makes that performer value land on Lucy's chin (on that table's axis)."""
    performer = open_performer("sim://hands_to_face?height=1.8&seed=2&noise=0")
    profile = PerformerProfile.from_dict(performer.calibration())
    retargeter = Retargeter(profile, lucy)
    truth = performer.ground_truth(np.arange(0, performer.period_s, 1 / 60))
    at_face = np.flatnonzero(truth.contacts["LM-palm.L~LM-face"])[0]
    sample = performer.sample(truth.times_s[at_face : at_face + 1])
    tables = retargeter.capture_row(sample, "hand.L.z", "LM-chin", "user:chin")
    row = {r.name: r for r in tables.rows("hand.L.z")}["user:chin"]
    assert row.performer == pytest.approx(retargeter.performer_values(sample)[0, 0, 2])
    assert row.character == pytest.approx(retargeter.character_values("LM-chin")[0, 2])
    q = np.zeros((1, 5, 3))
    q[0, 0, 2] = row.performer
    assert tables.evaluate(q)[0, 0, 2] == pytest.approx(row.character)


@pytest.mark.parametrize("method", [Retargeter, NaiveRetargeter])
def test_ik_targets_and_poles_describe_the_solved_limbs(method, lucy):
    pose, _, _ = run("hands_on_knees", "1.70", lucy, method)
    heads = pose.bone_heads()
    r = lucy.roles
    tips = heads[:, [r["hand.L"], r["hand.R"], r["foot.L"], r["foot.R"]]]
    np.testing.assert_allclose(pose.ik_targets, tips, atol=1e-9)
    for i, (a, b) in enumerate(
        [
            ("upper_arm.L", "forearm.L"),
            ("upper_arm.R", "forearm.R"),
            ("thigh.L", "shin.L"),
            ("thigh.R", "shin.R"),
        ]
    ):
        root, middle, tip = heads[:, r[a]], heads[:, r[b]], tips[:, i]
        normal = np.cross(middle - root, tip - root)
        # The pole lies in the limb's bend plane, on the side the middle joint bends to.
        offset = pose.ik_poles[:, i] - root
        assert np.abs(np.sum(offset * normal, -1) / np.linalg.norm(normal, axis=-1)).max() < 1e-6
        axis = (tip - root) / np.linalg.norm(tip - root, axis=-1, keepdims=True)
        bend = middle - root - np.sum((middle - root) * axis, -1, keepdims=True) * axis
        pole = offset - np.sum(offset * axis, -1, keepdims=True) * axis
        assert np.all(np.sum(bend * pole, -1) > 0)


def test_contact_radius_is_relative_to_the_performer(lucy):
    from lucy_live.addon.core.solver.options import RetargetOptions
    from lucy_live.addon.core.solver.plan import build_plan

    radii = {}
    for height in (1.20, 1.70, 2.10):
        sim = open_performer(f"sim://clap?height={height}")
        plan = build_plan(PerformerProfile.from_dict(sim.calibration()), lucy)
        radii[height] = plan.options.contact_radius
    assert radii[1.70] == pytest.approx(0.12)  # today's value for a 1.70 m performer
    assert radii[1.20] == pytest.approx(0.12 * 1.20 / 1.70)
    assert radii[2.10] == pytest.approx(0.12 * 2.10 / 1.70)
    # An absolute radius stays what it was given.
    sim = open_performer("sim://clap?height=2.10")
    plan = build_plan(
        PerformerProfile.from_dict(sim.calibration()), lucy, RetargetOptions(contact_radius=0.1)
    )
    assert plan.options.contact_radius == 0.1


@pytest.mark.parametrize("make", [Retargeter, NaiveRetargeter], ids=["tables", "naive"])
def test_fingers_added_apart_equal_the_whole_solve(make, lucy):
    """A bake solves on one thread and adds the fingers on another: the same pose."""
    performer = open_performer("sim://clap?height=1.7&seed=2")
    profile = PerformerProfile.from_dict(performer.calibration())
    samples = SensorSamples.coerce(performer.sample(np.arange(300) / performer.rate_hz))
    whole = make(profile, lucy).solve(samples, path="batch")
    solver = make(profile, lucy)
    apart = solver.solve(samples, path="batch", fingers=False)
    fingers = [i for role, i in lucy.roles.items() if role.startswith(("f_", "thumb"))]
    assert fingers
    assert not np.allclose(apart.rotations[:, fingers], whole.rotations[:, fingers])
    solver.add_fingers(apart, samples)
    np.testing.assert_array_equal(apart.rotations, whole.rotations)
    one = SensorSamples(
        samples.times_s[:1],
        samples.positions[:1],
        samples.orientations[:1],
        samples.valid[:1],
        samples.strain[:1],
    )
    with pytest.raises(ValueError, match="fingers=False is batch"):
        solver.solve(one, path="live", fingers=False)
