"""Every float function of the live path has its numpy twin, and each pair agrees.

The live solver (:mod:`lucy_live.addon.core.solver.live`), the float helpers
(:mod:`lucy_live.addon.core.scalar`) and the one-frame ``_one`` functions beside their
numpy functions repeat the batch path on Python floats for one frame. ``TWINS`` pairs
each float function with the numpy function it mirrors and a check on random input (one
realistic frame of a simulated take, turned and moved at random, then every stage's
inputs taken from the batch path at N = 1); ``test_every_float_function_has_a_twin``
fails when a float function is added without a pair, or when its docstring stops naming
its twin, so the pairing cannot drift silently. The state-sharing ``step`` methods (hold,
One Euro, planter), table evaluation and the rig channels are in the table too (with
their longer checks in ``test_scalar.py`` and ``test_rig_channels.py``); whole takes are
in ``test_live_frame_equivalence.py``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np
import pytest

from lucy_live.addon.core import feet, fingers, ik, rig_channels, scalar
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.feet import FootPlanter
from lucy_live.addon.core.filters import OneEuroFilter
from lucy_live.addon.core.normalise import LimbFrames
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import Retargeter
from lucy_live.addon.core.sensors import HoldLastValid
from lucy_live.addon.core.solver import batch, live
from lucy_live.addon.core.solver.state import SolverState
from lucy_live.addon.core.tables import CorrespondenceTables
from lucy_live.bridge.performers import open_performer
from lucy_live.common import rotation_arrays as quat
from lucy_live.common.body import FOOT_L, HAND_L, WAIST, SensorSamples
from lucy_live.common.body_volumes import BodyVolume
from lucy_live.rigs.bone_meshes import build_bone_meshes
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

RNG = np.random.default_rng(18)
TAKES = (
    "sim://clap?height=1.55&arm=1.08&leg=0.95&seed=7",
    "sim://hands_on_knees?height=1.9&arm=0.93&leg=1.05&seed=2",
    "sim://walk_in_place?height=1.8&seed=3",
)
FRAMES_PER_TAKE = 6


def close(got, want, atol=1e-9):
    np.testing.assert_allclose(
        np.asarray(got, float), np.asarray(want, float).reshape(np.shape(got)), rtol=0, atol=atol
    )


def floats(array):
    """An array as the live path holds it: a tuple for a vector or quaternion, lists of
    those for more (one frame)."""
    array = np.asarray(array, float)
    if array.ndim == 1:
        return tuple(array.tolist())
    return [floats(row) for row in array]


def limb_floats(solution, frame: int = 0):
    """A batch :class:`~ik.TwoBoneSolution` (N, 2, ...) at ``frame`` as the live path's per
    side (root, middle, end, normal, reached) tuples."""
    return [
        (
            floats(solution.root[frame, i]),
            floats(solution.middle[frame, i]),
            floats(solution.end[frame, i]),
            floats(solution.normal[frame, i]),
            bool(solution.reached[frame, i]),
        )
        for i in (0, 1)
    ]


def close_limbs(got, solution):
    for i in (0, 1):
        for k, name in enumerate(("root", "middle", "end", "normal")):
            close(got[i][k], getattr(solution, name)[0, i])
        assert got[i][4] == bool(solution.reached[0, i])


@dataclass(frozen=True)
class Frame:
    """One random frame (N = 1) and every batch stage's value for it, in stage order
    (the names of :func:`batch.solve_tables`; ``legs_hips``, ``legs_neck`` as the legs
    lowered them)."""

    solver: Retargeter
    frames: SensorSamples
    seg_q: np.ndarray
    points: np.ndarray
    palms: np.ndarray
    body: np.ndarray
    raw_ankles: np.ndarray
    mapped: np.ndarray
    char_waist: np.ndarray
    spine_q: np.ndarray
    hips: np.ndarray
    char_neck: np.ndarray
    targets: np.ndarray
    floor_weight: np.ndarray
    foot_q: np.ndarray
    planted: np.ndarray
    legs: ik.TwoBoneSolution
    leg_rot: tuple[np.ndarray, np.ndarray]
    legs_hips: np.ndarray
    legs_neck: np.ndarray

    @property
    def plan(self):
        return self.solver.plan

    def state(self) -> SolverState:
        """A fresh state (each path of a pair gets its own)."""
        return SolverState(self.plan)


def _random_frame(solver: Retargeter, samples: SensorSamples, i: int) -> SensorSamples:
    """Frame ``i``, turned about Z and moved at random, with some noise on every sensor."""
    turn = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), RNG.uniform(-np.pi, np.pi))
    shift = np.array([*RNG.normal(size=2), 0.0])  # metres, on the floor
    positions = quat.rotate(turn, samples.positions[i]) + shift
    positions = positions + RNG.normal(size=positions.shape) * 0.01
    orientations = quat.multiply(turn, samples.orientations[i])
    orientations = quat.normalise(orientations + RNG.normal(size=orientations.shape) * 0.02)
    strain = samples.strain[i] + RNG.normal(size=samples.strain[i].shape) * 0.05
    return SensorSamples(
        np.array([samples.times_s[i]]),
        positions[None],
        orientations[None],
        samples.valid[i : i + 1],
        strain[None],
    )


def _stages(solver: Retargeter, frames: SensorSamples) -> Frame:
    """Every stage of :func:`batch.solve_tables` on one frame, from a fresh state."""
    plan, state = solver.plan, SolverState(solver.plan)
    seg_q, points, palms, body, raw_ankles = batch.performer_extremities(plan, state, frames)
    mapped = batch.table_targets(plan, solver.tables, seg_q, points, body)
    char_waist, spine_q, hips, char_neck = batch.root_and_spine(
        plan, seg_q, points[:, WAIST], mapped[:, 4]
    )
    ankles = points[:, FOOT_L : FOOT_L + 2]
    targets, floor_weight, foot_q, planted = batch.ankle_targets(
        plan, state, frames.times_s, seg_q, char_waist, ankles, raw_ankles, mapped[:, 2:4]
    )
    legs, leg_rot, legs_hips, legs_neck = batch.solve_legs(
        plan, seg_q[:, WAIST], hips, char_neck, targets, floor_weight, foot_q
    )
    return Frame(
        solver,
        frames,
        seg_q,
        points,
        palms,
        body,
        raw_ankles,
        mapped,
        char_waist,
        spine_q,
        hips,
        char_neck,
        targets,
        floor_weight,
        foot_q,
        planted,
        legs,
        leg_rot,
        legs_hips,
        legs_neck,
    )


@pytest.fixture(scope="module")
def random_frames() -> list[Frame]:
    # Lucy with her body volumes (from her bone meshes), so keep_out_of_body runs.
    parts = {name: mesh.vertex_array() for name, mesh in build_bone_meshes(LUCY_LAYOUT).items()}
    lucy = Character.from_layout(LUCY_LAYOUT).with_body(parts)
    out = []
    for url in TAKES:
        performer = open_performer(url)
        solver = Retargeter(PerformerProfile.from_dict(performer.calibration()), lucy)
        samples = SensorSamples.coerce(performer.sample(np.arange(600) / performer.rate_hz))
        for i in RNG.choice(600, FRAMES_PER_TAKE, replace=False):
            out.append(_stages(solver, _random_frame(solver, samples, int(i))))
    return out


# ----------------------------------------------------------------------------------------
# The checks: each solves one random input both ways and compares.


def check_vector_arithmetic(_f: Frame):
    a, b, k = RNG.normal(size=3), RNG.normal(size=3), float(RNG.normal())
    close(scalar.add(tuple(a), tuple(b)), a + b)
    close(scalar.sub(tuple(a), tuple(b)), a - b)
    close(scalar.scale(tuple(a), k), a * k)
    close(scalar.dot(tuple(a), tuple(b)), np.dot(a, b))
    close(scalar.norm(tuple(a)), np.linalg.norm(a))


def check_smoothstep(_f: Frame):
    x = np.concatenate((RNG.normal(size=20) * 2, [0.0, 1.0, -0.0, 0.5]))
    close([scalar.smoothstep(v) for v in x.tolist()], feet.smoothstep(x))


def check_strain_to_curl(_f: Frame):
    raw, open_raw, closed = RNG.normal(size=(3, 8))
    closed[0] = open_raw[0]  # a zero span: numpy's inf, clipped
    closed[1], raw[1] = open_raw[1], open_raw[1]  # 0 / 0: NaN kept
    raw[2] = np.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        want = fingers.strain_to_curl(raw[None], open_raw, closed)[0]
    got = scalar.strain_to_curl(raw.tolist(), open_raw.tolist(), (closed - open_raw).tolist())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)  # NaN where NaN


def check_soft_reach(_f: Frame):
    for softness in (0.0, 0.02, 0.3):
        distance, total = RNG.uniform(0, 1.2), RNG.uniform(0.5, 1.0)
        close(
            scalar.soft_reach(distance, total, softness), ik.soft_reach(distance, total, softness)
        )


def check_unsoftened_distance(_f: Frame):
    for softness in (0.0, 0.02, 0.3):
        distance, total = RNG.uniform(0, 1.2), RNG.uniform(0.5, 1.0)
        weight = float(RNG.uniform(0, 1))
        close(
            scalar.unsoftened_distance(distance, total, softness, weight),
            ik.unsoftened_distance(distance, total, softness, weight),
        )


def _random_limb():
    root = RNG.normal(size=3) * 0.1
    target = root + RNG.normal(size=3) * 0.3
    bend = RNG.normal(size=3)
    return root, target, bend, float(RNG.uniform(0.2, 0.4)), float(RNG.uniform(0.2, 0.4))


def check_two_bone_ik(_f: Frame):
    root, target, bend, upper, lower = _random_limb()
    want = ik.two_bone_ik(root, target, upper, lower, bend, 0.02)
    got = scalar.two_bone_ik(tuple(root), tuple(target), upper, lower, tuple(bend), 0.02)
    for k, name in enumerate(("root", "middle", "end", "normal")):
        close(got[k], getattr(want, name))
    assert got[4] == bool(want.reached)


def check_scalar_limb_rotations(f: Frame):
    root, target, bend, upper, lower = _random_limb()
    want = ik.two_bone_ik(root, target, upper, lower, bend, 0.0)
    got = scalar.two_bone_ik(tuple(root), tuple(target), upper, lower, tuple(bend), 0.0)
    rest = f.plan.rest_frames.arm
    want_rot = ik.limb_rotations(want, ik.RestLimb(rest.bones[0], rest.normal[0]))
    got_rot = scalar.limb_rotations(
        *got[:4], floats(rest.bones[0]), tuple(rest.normal[0, 0].tolist())
    )
    close(got_rot[0], want_rot[0])
    close(got_rot[1], want_rot[1])


def check_swing_bend_direction(f: Frame):
    axis = RNG.normal(size=3)
    want = ik.swing_bend_direction(
        axis, batch.KNEE_REFERENCE_AXIS, batch.KNEE_WHEN_HANGING, batch.KNEE_BEND
    )
    got = scalar.swing_bend_direction(tuple(axis), f.plan.live.knee_axis, f.plan.live.knee_bend)
    close(got, want)


def check_pole(f: Frame):
    legs = f.legs
    for i in (0, 1):
        got = scalar.pole(*limb_floats(legs)[i][:3])
        close(got, batch.poles(legs)[0, i])


def check_flatten_on_floor(f: Frame):
    foot_q, lift = f.seg_q[0, FOOT_L : FOOT_L + 2], RNG.normal(size=2) * 0.05
    got = feet.flatten_on_floor_one(floats(foot_q), lift.tolist(), 0.04)
    close(got, feet.flatten_on_floor(foot_q, lift, 0.04))


def check_keep_above_floor(f: Frame):
    ankles = f.targets[0] - [0.0, 0.0, RNG.uniform(0.0, 0.2)]  # some below the floor
    got = feet.keep_above_floor_one(floats(ankles), floats(f.foot_q[0]), f.plan.live.foot_points)
    close(got, feet.keep_above_floor(ankles, f.foot_q[0], f.plan.foot_points))


def check_segments(f: Frame):
    time_s = float(f.frames.times_s[0])
    seg_q, points = live.segments(f.plan, f.state(), f.frames, time_s)
    want_q, want_points = batch.segments(f.plan, f.state(), f.frames)
    close(seg_q, want_q[0])
    close(points, want_points[0])


def check_filtered(f: Frame):
    points = floats(f.points[0])
    body = floats(f.body[0])
    grounded, got_body = live.filtered(f.state(), points, body, float(f.frames.times_s[0]))
    want_grounded, want_body = batch.filtered(f.state(), f.points, f.body, f.frames.times_s)
    close(grounded, want_grounded[0])
    close(got_body, want_body[0])


def check_performer_extremities(f: Frame):
    got = live.performer_extremities(f.plan, f.state(), f.frames, float(f.frames.times_s[0]))
    for value, want in zip(got, (f.seg_q, f.points, f.palms, f.body, f.raw_ankles), strict=True):
        close(value, want[0])


def check_normalise(f: Frame):
    relative = RNG.normal(size=(5, 3)) * 0.4
    close(
        live.normalise(f.plan.live.perf_norm, floats(relative)),
        f.plan.perf_frames.normalise(relative),
    )


def check_denormalise(f: Frame):
    values = RNG.normal(size=(5, 3))
    close(
        live.denormalise(f.plan.live.char_norm, values.reshape(15).tolist()),
        f.plan.char_frames.denormalise(values),
    )


def check_table_targets(f: Frame):
    got = live.table_targets(
        f.plan, f.solver.tables, floats(f.seg_q[0]), floats(f.points[0]), floats(f.body[0])
    )
    close(got, f.mapped[0])


def check_spine(f: Frame):
    got = live.spine(f.plan, floats(f.seg_q[0]), tuple(f.char_waist[0]))
    want = batch.spine(f.plan, f.seg_q, f.char_waist)
    for value, expected in zip(got, want, strict=True):
        close(value, expected[0])


def check_root_and_spine(f: Frame):
    got = live.root_and_spine(
        f.plan, floats(f.seg_q[0]), floats(f.points[0, WAIST]), floats(f.mapped[0, 4])
    )
    for value, expected in zip(got, (f.char_waist, f.spine_q, f.hips, f.char_neck), strict=True):
        close(value, expected[0])


def check_elbow_directions(f: Frame):
    chest, axes = f.seg_q[0, 1], RNG.normal(size=(2, 3)) * 0.5
    got = live.elbow_directions(f.plan, tuple(chest), floats(axes))
    close(got, batch.elbow_directions(chest[None], axes[None])[0])


def check_knee_directions(f: Frame):
    pelvis, axes, foot_q = f.seg_q[0, WAIST], RNG.normal(size=(2, 3)), f.foot_q[0]
    got = live.knee_directions(f.plan, tuple(pelvis), floats(axes), floats(foot_q))
    close(got, batch.knee_directions(pelvis[None], axes[None], foot_q[None])[0])


def check_limb_rotations(f: Frame):
    uppers, lowers = live.limb_rotations(limb_floats(f.legs), f.plan.live.rest_leg)
    want = ik.limb_rotations(f.legs, f.plan.rest_frames.leg)
    close(uppers, want[0][0])
    close(lowers, want[1][0])


def check_performer_legs(f: Frame):
    legs, thigh_q = live.performer_legs(f.plan, floats(f.seg_q[0]), floats(f.points[0]))
    want_legs, want_thigh = batch.performer_legs(f.plan, f.seg_q, f.points)
    close_limbs(legs, want_legs)
    close(thigh_q, want_thigh[0])


def check_performer_arms(f: Frame):
    arms = live.performer_arms(f.plan, floats(f.seg_q[0]), floats(f.points[0]))
    close_limbs(arms, batch.performer_arms(f.plan, f.seg_q, f.points))


def check_planted_feet(f: Frame):
    ankles = f.raw_ankles[0]
    lift = RNG.uniform(-0.01, 0.05, size=2)
    live_state, batch_state = f.state(), f.state()
    for step in range(3):  # the first frame, then speeds from the last one
        moved = ankles + RNG.normal(size=ankles.shape) * 0.002 * step
        time_s = float(f.frames.times_s[0]) + step / 60
        got = live.planted_feet(f.plan, live_state, floats(moved), lift.tolist(), time_s)
        want = batch.planted_feet(f.plan, batch_state, moved[None], lift[None], np.array([time_s]))
        assert got == want[0].tolist()


def check_ankle_targets(f: Frame):
    got = live.ankle_targets(
        f.plan,
        f.state(),
        float(f.frames.times_s[0]),
        floats(f.seg_q[0]),
        tuple(f.char_waist[0]),
        floats(f.points[0, FOOT_L : FOOT_L + 2]),
        floats(f.raw_ankles[0]),
        floats(f.mapped[0, 2:4]),
    )
    for value, want in zip(got, (f.targets, f.floor_weight, f.foot_q, f.planted), strict=True):
        close(value, want[0])


def check_reach_drop(f: Frame):
    hip_joints = f.legs.root[0]
    targets = hip_joints + RNG.normal(size=(2, 3)) * 0.6
    on_floor = RNG.uniform(0, 1, size=2)
    got = live.reach_drop(f.plan, floats(hip_joints), floats(targets), on_floor.tolist())
    close(got, batch.reach_drop(f.plan, hip_joints[None], targets[None], on_floor[None])[0])


def check_solve_legs(f: Frame):
    legs, leg_rot, hips, neck = live.solve_legs(
        f.plan,
        tuple(f.seg_q[0, WAIST]),
        tuple(f.hips[0]),
        tuple(f.char_neck[0]),
        floats(f.targets[0]),
        f.floor_weight[0].tolist(),
        floats(f.foot_q[0]),
    )
    close_limbs(legs, f.legs)
    close(leg_rot[0], f.leg_rot[0][0])
    close(leg_rot[1], f.leg_rot[1][0])
    close(hips, f.legs_hips[0])
    close(neck, f.legs_neck[0])


def check_performer_landmarks(f: Frame):
    got = live.performer_landmarks(f.plan, floats(f.seg_q[0]), floats(f.points[0]))
    close(got, batch.performer_landmarks(f.plan, f.seg_q, f.points)[0])


def _leg_rot_floats(f: Frame):
    return floats(f.leg_rot[0][0]), floats(f.leg_rot[1][0])


def _body_args(f: Frame):
    """(live, batch) arguments after the plan of the functions that follow the solved
    body (spine, hips, neck, legs): floats of frame 0, and row 0 of the arrays."""
    live_args = (
        floats(f.spine_q[0]),
        tuple(f.legs_hips[0]),
        tuple(f.legs_neck[0]),
        limb_floats(f.legs),
        _leg_rot_floats(f),
    )
    batch_args = (np.array([0]), f.spine_q, f.legs_hips, f.legs_neck, f.legs, f.leg_rot)
    return live_args, batch_args


def check_character_landmarks(f: Frame):
    live_args, batch_args = _body_args(f)
    got = live.character_landmarks(f.plan, *live_args)
    want = batch.character_landmarks(f.plan, *batch_args)
    close(got, want[0])


def check_touch_slot_frames(f: Frame):
    live_args, batch_args = _body_args(f)
    got = live.touch_slot_frames(f.plan, *live_args)
    origin, q = batch.touch_slot_frames(f.plan, *batch_args)
    close(got[0], origin[0])
    close(got[1], q[0])


def check_push_out_of_volume(f: Frame):
    for _slot, volume in f.plan.body_volumes:
        middle = volume.start + 0.5 * volume.length * volume.axis
        points = middle + RNG.normal(size=(8, 3)) * 1.5 * volume.radii.max()
        want = volume.push_out(points)
        for point, wanted in zip(points, want, strict=True):
            got = scalar.push_out_of_volume(
                tuple(point),
                tuple(volume.start),
                tuple(volume.axis),
                volume.length,
                tuple(map(tuple, volume.basis)),
                tuple(volume.stations),
                tuple(map(tuple, volume.radii)),
            )
            close(got, wanted)


def check_semi_axes_at(f: Frame):
    for _slot, volume in f.plan.body_volumes:
        stations = tuple(volume.stations)
        # Before, between, on and past the stations.
        alongs = np.concatenate(
            (RNG.uniform(stations[0] - 0.05, stations[-1] + 0.05, 6), volume.stations)
        )
        want = volume.semi_axes(alongs)
        for along, wanted in zip(alongs, want, strict=True):
            close(
                scalar.semi_axes_at(float(along), stations, tuple(map(tuple, volume.radii))), wanted
            )


def check_keep_out_of_body(f: Frame):
    """Palm targets put inside the body volumes (and, for the other hand, anywhere)
    come out the same way on both paths, and do move."""
    args = (f.spine_q, f.legs_hips, f.legs_neck, f.legs, f.leg_rot)
    origin, q = batch.touch_slot_frames(f.plan, np.array([0]), *args)
    slot, volume = f.plan.body_volumes[RNG.integers(len(f.plan.body_volumes))]
    inside = volume.start + volume.length * RNG.uniform(0.3, 0.7) * volume.axis
    inside = inside + RNG.normal(size=3) * 0.2 * volume.radii.min()
    targets = np.stack(
        (
            origin[0, slot] + quat.rotate(q[0, slot], inside),
            f.palms[0, 1] + RNG.normal(size=3) * 0.05,
        )
    )[None]
    hand_q = f.seg_q[:, HAND_L : HAND_L + 2]
    want = batch.keep_out_of_body(f.plan, targets, hand_q, *args)
    assert np.linalg.norm(want[0, 0] - targets[0, 0]) > 1e-4  # the inside palm was pushed
    got = live.keep_out_of_body(
        f.plan,
        floats(targets[0]),
        floats(hand_q[0]),
        floats(f.spine_q[0]),
        tuple(f.legs_hips[0]),
        tuple(f.legs_neck[0]),
        limb_floats(f.legs),
        _leg_rot_floats(f),
    )
    close(got, want[0])


def check_draw_to_landmarks(f: Frame):
    k = len(f.plan.touch_perf_seg)
    radius = f.plan.options.contact_radius
    gap = RNG.normal(size=(1, k, 2, 3)) * radius * 0.6  # some landmarks in reach
    gap[0, :, 1] *= 4.0  # the right palm mostly out of reach
    distance = np.linalg.norm(gap, axis=-1)
    strength = feet.smoothstep(1.0 - distance.min(axis=1) / radius)
    targets = f.palms + RNG.normal(size=(1, 2, 3)) * 0.05
    hand_q = f.seg_q[:, HAND_L : HAND_L + 2]
    want = batch.draw_to_landmarks(
        f.plan,
        targets,
        gap,
        distance,
        strength,
        hand_q,
        f.spine_q,
        f.legs_hips,
        f.legs_neck,
        f.legs,
        f.leg_rot,
    )
    got = live.draw_to_landmarks(
        f.plan,
        floats(targets[0]),
        [floats(gap[0, :, i]) for i in (0, 1)],
        distance[0].T.tolist(),
        strength[0].tolist(),
        floats(hand_q[0]),
        floats(f.spine_q[0]),
        tuple(f.legs_hips[0]),
        tuple(f.legs_neck[0]),
        limb_floats(f.legs),
        _leg_rot_floats(f),
    )
    close(got, want[0])


def check_palm_to_palm(f: Frame):
    palms = f.palms[0].copy()
    palms[1] = palms[0] + RNG.normal(size=3) * f.plan.options.contact_radius * 0.5
    targets = palms + RNG.normal(size=(2, 3)) * 0.05
    got = live.palm_to_palm(f.plan, floats(targets), floats(palms))
    close(got, batch.palm_to_palm(f.plan, targets[None], palms[None])[0])


def _hand_inputs(f: Frame):
    """(live, batch) arguments of refine_contacts after the targets."""
    hand_q = f.seg_q[:, HAND_L : HAND_L + 2]
    batch_args = (
        f.palms,
        hand_q,
        f.seg_q,
        f.points,
        f.spine_q,
        f.legs_hips,
        f.legs_neck,
        f.legs,
        f.leg_rot,
    )
    live_args = (
        floats(f.palms[0]),
        floats(hand_q[0]),
        floats(f.seg_q[0]),
        floats(f.points[0]),
        floats(f.spine_q[0]),
        tuple(f.legs_hips[0]),
        tuple(f.legs_neck[0]),
        limb_floats(f.legs),
        _leg_rot_floats(f),
    )
    return live_args, batch_args


def check_refine_contacts(f: Frame):
    targets = f.palms + RNG.normal(size=(1, 2, 3)) * 0.05
    live_args, batch_args = _hand_inputs(f)
    got = live.refine_contacts(f.plan, floats(targets[0]), *live_args)
    want = batch.refine_contacts(f.plan, targets, *batch_args)
    close(got, want[0])


def check_solve_arms(f: Frame):
    (palms, _hand_q, *rest), (b_palms, _b_hand_q, *b_rest) = _hand_inputs(f)
    seg_q, points, *after = rest
    b_seg_q, b_points, *b_after = b_rest
    arms, arm_rot = live.solve_arms(f.plan, seg_q, points, palms, *after, floats(f.mapped[0, 0:2]))
    want_arms, want_rot = batch.solve_arms(
        f.plan, b_seg_q, b_points, b_palms, *b_after, f.mapped[:, 0:2]
    )
    close_limbs(arms, want_arms)
    close(arm_rot[0], want_rot[0][0])
    close(arm_rot[1], want_rot[1][0])


def check_assemble(f: Frame):
    arm_rot = (
        quat.normalise(RNG.normal(size=(1, 2, 4))),
        quat.normalise(RNG.normal(size=(1, 2, 4))),
    )
    hand_q = f.seg_q[:, HAND_L : HAND_L + 2]
    want = batch.assemble(f.plan, 1, f.spine_q, arm_rot, f.leg_rot, hand_q, f.foot_q)
    got = live.assemble(
        f.plan,
        floats(f.spine_q[0]),
        (floats(arm_rot[0][0]), floats(arm_rot[1][0])),
        _leg_rot_floats(f),
        floats(hand_q[0]),
        floats(f.foot_q[0]),
    )
    close(got, want[0])


def check_fingers(f: Frame):
    world = quat.normalise(RNG.normal(size=(1, f.plan.bone_count, 4)))
    got = floats(world[0])
    batch.fingers(f.plan, f.frames, world)
    live.fingers(f.plan, f.frames, got)
    close(got, world[0])


def _poses_equal(got, want):
    for name in ("rotations", "hips_position", "ik_targets", "ik_poles", "planted"):
        close(getattr(got, name), getattr(want, name))


def check_solve_tables(f: Frame):
    got = live.solve_tables(f.plan, f.state(), f.solver.tables, f.frames)
    _poses_equal(got, batch.solve_tables(f.plan, f.state(), f.solver.tables, f.frames))


def check_solve_naive(f: Frame):
    plan = f.plan
    got = live.solve_naive(plan, SolverState(plan, filter_twist=False), f.frames)
    want = batch.solve_naive(plan, SolverState(plan, filter_twist=False), f.frames)
    _poses_equal(got, want)


def check_hold_step(f: Frame):
    live_hold, batch_hold = f.state().hold, f.state().hold
    for step in range(3):
        frames = f.frames
        valid = RNG.random(frames.valid.shape) > 0.3
        one = SensorSamples(
            frames.times_s + step, frames.positions, frames.orientations, valid, frames.strain
        )
        got_p, got_q = live_hold.step(one)
        want_p, want_q = batch_hold(one)
        close(got_p, want_p[0])
        close(got_q, want_q[0])


def check_one_euro_step(f: Frame):
    live_filter, batch_filter = f.state().point_filter, f.state().point_filter
    values = f.points[0] + RNG.normal(size=(4, 7, 3)).cumsum(axis=0) * 0.01
    for step in range(4):
        time_s = float(f.frames.times_s[0]) + step / 60
        got = live_filter.step(values[step].tolist(), time_s, (7, 3))
        close(got, batch_filter(values[step][None], np.array([time_s]))[0])


def check_planter_step(f: Frame):
    live_planter, batch_planter = f.state().planter, f.state().planter
    free = RNG.normal(size=(6, 2, 2)).cumsum(axis=0) * 0.01
    contact = RNG.random((6, 2)) > 0.4
    for step in range(6):
        time_s = step / 60
        got = live_planter.step(free[step].tolist(), contact[step].tolist(), time_s)
        want = batch_planter(free[step][None], contact[step][None], np.array([time_s]))
        close(got, want[0])


def check_evaluate_one(f: Frame):
    values = RNG.normal(size=(5, 3)) * 1.5
    got = f.solver.tables.evaluate_one(values.reshape(15).tolist())
    close(got, f.solver.tables.evaluate(values[None])[0])


def _rest_matrices(c: Character) -> np.ndarray:
    rest = np.zeros((len(c.bone_names), 4, 4))
    rest[:, :3, :3] = quat.to_matrix(c.rest_orientations)
    rest[:, :3, 3] = c.rest_heads
    rest[:, 3, 3] = 1.0
    return rest


def check_channels_one(f: Frame):
    c = f.plan.character
    pose = batch.solve_tables(f.plan, f.state(), f.solver.tables, f.frames)
    deform = {b.name for b in LUCY_LAYOUT.deform_bones}
    for target in ("ik", "fk"):
        channel_plan = rig_channels.build_channel_plan(
            c, c.bone_names, _rest_matrices(c), c.parents, deform, target
        )
        rotation, location = rig_channels.channels_one(channel_plan, pose)
        want_rotation, want_location = rig_channels.channels(channel_plan, pose)
        # Without a previous frame each quaternion keeps the sign its conversion gives.
        sign = np.where(np.sum(rotation * want_rotation, axis=-1, keepdims=True) < 0, -1.0, 1.0)
        close(rotation * sign, want_rotation)
        close(location, want_location)


# ----------------------------------------------------------------------------------------
# The table: float function, numpy twin (the name its docstring gives), check.

TWINS = [
    (scalar.add, np.add, check_vector_arithmetic),
    (scalar.sub, np.subtract, check_vector_arithmetic),
    (scalar.scale, np.multiply, check_vector_arithmetic),
    (scalar.dot, np.dot, check_vector_arithmetic),
    (scalar.norm, np.linalg.norm, check_vector_arithmetic),
    (scalar.smoothstep, feet.smoothstep, check_smoothstep),
    (scalar.strain_to_curl, fingers.strain_to_curl, check_strain_to_curl),
    (scalar.soft_reach, ik.soft_reach, check_soft_reach),
    (scalar.unsoftened_distance, ik.unsoftened_distance, check_unsoftened_distance),
    (scalar.semi_axes_at, BodyVolume.semi_axes, check_semi_axes_at),
    (scalar.push_out_of_volume, BodyVolume.push_out, check_push_out_of_volume),
    (scalar.two_bone_ik, ik.two_bone_ik, check_two_bone_ik),
    (scalar.limb_rotations, ik.limb_rotations, check_scalar_limb_rotations),
    (scalar.swing_bend_direction, ik.swing_bend_direction, check_swing_bend_direction),
    (scalar.pole, batch.poles, check_pole),
    (feet.flatten_on_floor_one, feet.flatten_on_floor, check_flatten_on_floor),
    (feet.keep_above_floor_one, feet.keep_above_floor, check_keep_above_floor),
    (live.segments, batch.segments, check_segments),
    (live.filtered, batch.filtered, check_filtered),
    (live.performer_extremities, batch.performer_extremities, check_performer_extremities),
    (live.normalise, LimbFrames.normalise, check_normalise),
    (live.denormalise, LimbFrames.denormalise, check_denormalise),
    (live.table_targets, batch.table_targets, check_table_targets),
    (live.spine, batch.spine, check_spine),
    (live.root_and_spine, batch.root_and_spine, check_root_and_spine),
    (live.elbow_directions, batch.elbow_directions, check_elbow_directions),
    (live.knee_directions, batch.knee_directions, check_knee_directions),
    (live.limb_rotations, ik.limb_rotations, check_limb_rotations),
    (live.performer_legs, batch.performer_legs, check_performer_legs),
    (live.performer_arms, batch.performer_arms, check_performer_arms),
    (live.planted_feet, batch.planted_feet, check_planted_feet),
    (live.ankle_targets, batch.ankle_targets, check_ankle_targets),
    (live.reach_drop, batch.reach_drop, check_reach_drop),
    (live.solve_legs, batch.solve_legs, check_solve_legs),
    (live.performer_landmarks, batch.performer_landmarks, check_performer_landmarks),
    (live.character_landmarks, batch.character_landmarks, check_character_landmarks),
    (live.touch_slot_frames, batch.touch_slot_frames, check_touch_slot_frames),
    (live.keep_out_of_body, batch.keep_out_of_body, check_keep_out_of_body),
    (live.draw_to_landmarks, batch.draw_to_landmarks, check_draw_to_landmarks),
    (live.palm_to_palm, batch.palm_to_palm, check_palm_to_palm),
    (live.refine_contacts, batch.refine_contacts, check_refine_contacts),
    (live.solve_arms, batch.solve_arms, check_solve_arms),
    (live.assemble, batch.assemble, check_assemble),
    (live.fingers, batch.fingers, check_fingers),
    (live.solve_tables, batch.solve_tables, check_solve_tables),
    (live.solve_naive, batch.solve_naive, check_solve_naive),
    # The one-frame methods and functions beside their numpy ones.
    (HoldLastValid.step, HoldLastValid.__call__, check_hold_step),
    (OneEuroFilter.step, OneEuroFilter.__call__, check_one_euro_step),
    (FootPlanter.step, FootPlanter.__call__, check_planter_step),
    (CorrespondenceTables.evaluate_one, CorrespondenceTables.evaluate, check_evaluate_one),
    (rig_channels.channels_one, rig_channels.channels, check_channels_one),
]


@pytest.mark.parametrize(
    ("float_twin", "numpy_twin", "check"),
    TWINS,
    ids=[f"{f.__module__.rsplit('.', 1)[-1]}.{f.__qualname__}" for f, _n, _c in TWINS],
)
def test_each_float_function_equals_its_numpy_twin(float_twin, numpy_twin, check, random_frames):
    for frame in random_frames:
        check(frame)


def _float_functions():
    """Every public function of the float modules, and the ``_one`` twins beside numpy
    functions in the modules the live path uses."""
    out = []
    for module in (live, scalar):
        out += [
            f
            for name, f in vars(module).items()
            if inspect.isfunction(f)
            and f.__module__ == module.__name__
            and not name.startswith("_")
        ]
    out += [f for name, f in vars(feet).items() if inspect.isfunction(f) and name.endswith("_one")]
    return out


def test_every_float_function_has_a_twin():
    """A float function added without a pair, or whose docstring stops naming its twin,
    fails here; so does a pair whose numpy side has gone."""
    paired = {f: twin for f, twin, _check in TWINS}
    missing = [f"{f.__module__}.{f.__name__}" for f in _float_functions() if f not in paired]
    assert not missing, f"float functions without a numpy twin in TWINS: {missing}"
    for f, twin in paired.items():
        assert callable(twin)
        doc = inspect.getdoc(f) or ""
        assert twin.__name__ in doc, f"{f.__name__}'s docstring does not name {twin.__name__}"
        if f.__module__ == live.__name__ and twin.__module__ == batch.__name__:
            assert f.__name__ == twin.__name__, "a live twin has its batch function's name"


def test_a_twin_is_not_its_own_check():
    """The table compares two different functions (a float one against numpy)."""
    for f, twin, _check in TWINS:
        assert f is not twin
