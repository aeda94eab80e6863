"""Retargeting quality and speed: correspondence tables against the naive baseline.

Writes ``docs/retarget-quality.md``: per simulated performer (1.55, 1.70, 1.90 m, with
different limb ratios) and per real CMU capture (``../shared/data/mocap``), the contact
error at the performer's own contact frames (real clips: the joint and landmark gaps at
the performer's own contacts from its joint distances, at real size and 0.85x and 1.15x),
the spread of Lucy's palms across performers, planted-foot slide, the lowest foot point
and the turning drift; then the solver's speed (one live frame, median; a whole 18,000-frame take).

Run: ``.venv/bin/python bench/retarget_quality.py`` (``make bench``). Real clips are
skipped, with a note in the table, when ``../shared/data`` is absent.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile, refine_landmark
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.addon.core.solver import batch
from lucy_live.bridge.performers import open_performer
from lucy_live.common.body import SensorSamples
from lucy_live.quality import metrics
from lucy_live.rigs.lucy_layout import LUCY_LAYOUT

REPO = Path(__file__).resolve().parents[1]

MOCAP = REPO.parent / "shared" / "data" / "mocap"
OUT = REPO / "docs" / "retarget-quality.md"

PERFORMERS = {
    "1.55 m (long arms, short legs)": "height=1.55&arm=1.08&leg=0.95&shoulders=0.95",
    "1.70 m (average)": "height=1.70",
    "1.90 m (short arms, long legs)": "height=1.90&arm=0.93&leg=1.05&shoulders=1.05",
}
CONTACT_MOTIONS = ("clap", "hands_to_face", "hands_on_head", "hands_on_knees", "hands_on_hips")
FOOT_MOTIONS = ("walk_in_place", "step", "turn", "calisthenics")
SPREAD_MOTIONS = (*CONTACT_MOTIONS, "arms_spread", "arms_overhead", "calisthenics")

# Real clips: (file, what, [(performer joint, joint, palm landmark, landmark)], fraction).
# A contact is the performer's own joint distance under ``fraction`` x stature, set once
# from SOURCES.md's descriptions of the clips (claps: wrists < 6 cm; hand on hip and
# hands on knees: wrist about 7 cm from the joint), never from the scores below.
CONTACT_CLIPS = (
    ("cmu_daz/14_17.bvh", "claps", (("wrist.L", "wrist.R", "LM-palm.L", "LM-palm.R"),), 0.045),
    (
        "cmu_max/131_01.bvh",
        "hand on hip",
        (
            ("wrist.L", "hip.L", "LM-palm.L", "LM-hip.L"),
            ("wrist.R", "hip.R", "LM-palm.R", "LM-hip.R"),
        ),
        0.055,
    ),
    (
        "cmu_daz/14_32.bvh",
        "hands on knees",
        (
            ("wrist.L", "knee.L", "LM-palm.L", "LM-knee.L"),
            ("wrist.R", "knee.R", "LM-palm.R", "LM-knee.R"),
        ),
        0.055,
    ),
)
WALK_CLIPS = ("cmu_max/131_01.bvh", "cmu_daz/16_15.bvh")
# Clips never scored against the goal: the solver's choices were made on these (the
# performer's knee rule, the hips' reach drop cap); their slide is shown for the record.
HELD_OUT_CLIPS = (
    "cmu_max/14_14.bvh",
    "cmu_daz/14_07.bvh",
    "cmu_daz/13_14.bvh",
    "cmu_daz/14_05.bvh",
    "cmu_daz/14_17.bvh",
)
SCALES = (0.85, 1.0, 1.15)
BAKE_FPS = 30.0  # the scene rate `lucy bake` resamples a take to
EPISODE_GAP_S = 0.5  # contact runs closer than this are one episode
GOAL_GAP_M = 0.015  # issue 10: within 1.5 cm of the performer's own scaled distance
GOAL_SLIDE_M = 0.002  # and planted feet under 2 mm per frame
CHARACTER_JOINT = {
    "wrist.L": "hand.L",
    "wrist.R": "hand.R",
    "hip.L": "thigh.L",
    "hip.R": "thigh.R",
    "knee.L": "shin.L",
    "knee.R": "shin.R",
}


def cm(value: float) -> str:
    return f"{value * 100:.1f}"


def solve_both(profile, lucy, samples):
    tables = Retargeter(profile, lucy).solve(samples)
    naive = NaiveRetargeter(profile, lucy).solve(samples)
    return tables, naive


def simulated(lucy) -> tuple[list[str], dict]:
    lines = []
    spread_poses: dict[str, dict[str, list]] = {
        m: {"tables": [], "naive": []} for m in SPREAD_MOTIONS
    }
    contact_rows, foot_rows = [], []
    worst = {"contact": 0.0, "slide": 0.0, "lowest": 1.0}
    for label, params in PERFORMERS.items():
        for motion in dict.fromkeys(CONTACT_MOTIONS + FOOT_MOTIONS + SPREAD_MOTIONS):
            performer = open_performer(f"sim://{motion}?{params}&seed=7")
            times = np.arange(0, performer.period_s, 1 / performer.rate_hz)
            profile = PerformerProfile.from_dict(performer.calibration())
            samples = performer.sample(times)
            truth = performer.ground_truth(times)
            tables, naive = solve_both(profile, lucy, samples)
            if motion in SPREAD_MOTIONS:
                spread_poses[motion]["tables"].append(tables)
                spread_poses[motion]["naive"].append(naive)
            if motion in CONTACT_MOTIONS:
                hand = {k: v for k, v in truth.contacts.items() if "floor" not in k}
                t_err = metrics.contact_errors(tables, hand)
                n_err = metrics.contact_errors(naive, hand)
                for name in t_err:
                    frames = int(hand[name].sum())
                    contact_rows.append(
                        f"| {label} | {motion} | {name} | {frames} | {cm(t_err[name])} "
                        f"| {cm(n_err[name])} |"
                    )
                    worst["contact"] = max(worst["contact"], t_err[name])
            if motion in FOOT_MOTIONS:
                planted = np.stack(
                    (truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1
                )
                t_slide = metrics.foot_slide(tables, planted)
                n_slide = metrics.foot_slide(naive, planted)
                t_low = metrics.lowest_foot_point(tables)
                n_low = metrics.lowest_foot_point(naive)
                foot_rows.append(
                    f"| {label} | {motion} | {cm(t_slide)} | {cm(n_slide)} | {cm(t_low)} "
                    f"| {cm(n_low)} |"
                )
                worst["slide"] = max(worst["slide"], t_slide)
                worst["lowest"] = min(worst["lowest"], t_low)
    lines += [
        "## Simulated performers",
        "",
        "Performers from `sim://` (``bridge/performers/sim.py``): Winter's segment ratios "
        "scaled to the stature, with the limb ratios named; sensor noise 1 mm and 0.3 deg; "
        "one loop of each motion at 60 Hz, seed 7. Character: Lucy (`rigs/lucy_layout.py`).",
        "",
        "### Contact error (cm): distance between Lucy's two landmarks at the performer's "
        "contact frames (the performer's own distance is 0 there)",
        "",
        "| performer | motion | contact | frames | tables | naive |",
        "|---|---|---|---|---|---|",
        *contact_rows,
        "",
        "### Cross-performer spread (cm RMS): Lucy's palms relative to her chest, across the "
        "three performers doing the same motion",
        "",
        "| motion | tables | naive |",
        "|---|---|---|",
    ]
    for motion, poses in spread_poses.items():
        t_spread = metrics.cross_performer_spread(poses["tables"])
        n_spread = metrics.cross_performer_spread(poses["naive"])
        lines.append(f"| {motion} | {cm(t_spread)} | {cm(n_spread)} |")
        worst["spread"] = max(worst.get("spread", 0.0), t_spread)
    lines += [
        "",
        "### Feet (cm): largest horizontal slide of a sole between two frames in which the "
        "performer's foot is planted; lowest heel/sole/toe point (negative: below the floor)",
        "",
        "| performer | motion | slide, tables | slide, naive | lowest, tables | lowest, naive |",
        "|---|---|---|---|---|---|",
        *foot_rows,
        "",
    ]
    drift_rows = []
    for label, params in PERFORMERS.items():
        performer = open_performer(f"sim://turn?{params}&seed=7&neck_noise_deg=2")
        times = np.arange(0, performer.period_s, 1 / performer.rate_hz)
        profile = PerformerProfile.from_dict(performer.calibration())
        tables, naive = solve_both(profile, lucy, performer.sample(times))
        turning = times >= 0.2
        t_drift = metrics.turning_drift(tables, turning)
        n_drift = metrics.turning_drift(naive, turning)
        drift_rows.append(f"| {label} | {cm(t_drift)} | {cm(n_drift)} |")
        worst["drift"] = max(worst.get("drift", 0.0), t_drift)
    lines += [
        "### Turning drift (cm): a full turn on the spot holding a pose, +-2 deg of noise "
        "on the neck sensor; largest distance of a palm from its mean place relative to "
        "Lucy's chest, from the start of the turn (0.2 s)",
        "",
        "| performer | tables | naive |",
        "|---|---|---|",
        *drift_rows,
        "",
    ]
    return lines, worst


def _segment_poses(profile, frames, lucy):
    """The performer's segment poses as the solver sees them: name -> (origins, quats)."""
    probe = Retargeter(profile, lucy)
    seg_q, points = batch.segments(probe.plan, probe.state, frames)
    legs, thigh_q = batch.performer_legs(probe.plan, seg_q, points)
    return {
        "pelvis": (points[:, 0], seg_q[:, 0]),
        "chest": (points[:, 1], seg_q[:, 1]),
        "head": (points[:, 2], seg_q[:, 2]),
        "hand.L": (points[:, 3], seg_q[:, 3]),
        "hand.R": (points[:, 4], seg_q[:, 4]),
        "thigh.L": (legs.root[:, 0], thigh_q[:, 0]),
        "thigh.R": (legs.root[:, 1], thigh_q[:, 1]),
    }


def touched_on(profile: PerformerProfile, samples, lucy, landmark: str, side: str, frames):
    """``profile`` with ``landmark`` moved to where the ``side`` palm was at ``frames``
    (bool (N,)): a calibration touch, taken from other episodes than the scored ones."""
    if landmark.startswith("LM-palm") or not frames.any():
        return profile
    frames_s = SensorSamples.coerce(samples)
    index = np.flatnonzero(frames)
    touch = SensorSamples(
        frames_s.times_s[index],
        frames_s.positions[index],
        frames_s.orientations[index],
        frames_s.valid[index],
        frames_s.strain[index],
    )
    origin, orientation = _segment_poses(profile, touch, lucy)[profile.landmarks[landmark][0]]
    return refine_landmark(profile, landmark, side, touch, (origin, orientation))


def landmark_distance(profile, samples, lucy, a: str, b: str) -> np.ndarray:
    """The performer's own distance (N,) between two of ``profile``'s landmarks."""
    from lucy_live.common import rotation_arrays as quat

    poses = _segment_poses(profile, SensorSamples.coerce(samples), lucy)

    def position(name):
        segment, offset = profile.landmarks[name]
        origin, q = poses[segment]
        return origin + quat.rotate(q, offset)

    return np.linalg.norm(position(a) - position(b), axis=-1)


def episodes(contact: np.ndarray, fps: float) -> list[np.ndarray]:
    """The contact frames split into episodes (bool masks), runs closer than
    :data:`EPISODE_GAP_S` merged."""
    index = np.flatnonzero(contact)
    if len(index) == 0:
        return []
    breaks = np.flatnonzero(np.diff(index) > EPISODE_GAP_S * fps)
    out = []
    for run in np.split(index, breaks + 1):
        mask = np.zeros(len(contact), bool)
        mask[run] = True
        out.append(mask)
    return out


def _joint_distance(pose, lucy, a: str, b: str) -> np.ndarray:
    heads = pose.bone_heads()
    ia, ib = lucy.roles[CHARACTER_JOINT[a]], lucy.roles[CHARACTER_JOINT[b]]
    return np.linalg.norm(heads[:, ia] - heads[:, ib], axis=-1)


def _score(pose, lucy, pair, own_joint, own_lm, ratio, frames):
    """(Lucy's joint distance, joint gap, landmark gap) means at ``frames``, metres."""
    a, b, la, lb = pair
    joint = _joint_distance(pose, lucy, a, b)
    lms = pose.landmarks((la, lb))
    lm = np.linalg.norm(lms[la] - lms[lb], axis=-1)
    joint_gap = np.abs(joint - own_joint * ratio)[frames].mean()
    lm_gap = np.abs(lm - own_lm * ratio)[frames].mean()
    return joint[frames].mean(), joint_gap, lm_gap


def _slide(points: np.ndarray, held: np.ndarray):
    """Horizontal steps (N-1, F) of ``points`` (N, F, 3) at ``held``: max and mean as mm
    text, and the max in metres."""
    step = np.linalg.norm(np.diff(points[..., :2], axis=0), axis=-1)[held]
    return f"{step.max() * 1000:.1f}", f"{step.mean() * 1000:.2f}", float(step.max())


def real_clips(lucy) -> list[str]:
    lines = [
        "## Real captures (CMU, `../shared/data/mocap`)",
        "",
        "The plain product path: each clip played through `bvh://` virtual sensors (what "
        "`lucy-bridge record bvh://...` records; frame 1 dropped where it is a T or rest "
        f"pose), resampled to {BAKE_FPS:g} frames/s as `lucy bake` does, retargeted with the "
        "profile the take carries (derived from the skeleton: landmarks by the anatomical "
        "rule shared with the character, no touches), at real size and with the skeleton "
        "scaled 0.85x and 1.15x (`scale=` in the URL). Contact frames are the performer's "
        "own, from its joint distances (wrist to wrist, wrist to hip joint, wrist to knee "
        "joint under a fraction of its stature fixed from SOURCES.md: "
        + ", ".join(f"{what} {frac:g}" for _, what, _, frac in CONTACT_CLIPS)
        + "). 'performer' is its own joint distance there scaled by Lucy's height ratio "
        "(what a perfect retarget gives); 'Lucy' her distance between the same joints; "
        "'joint gap' and 'landmark gap' the mean absolute difference from the performer's "
        "own scaled distance between the joints and between the landmarks (palm to "
        "landmark). Rows 'touched on other episodes' first move the touched landmark to "
        "where the palm was in the clip's *other* contact episodes (a calibration touch; "
        "never the episode scored), then score each episode in turn. The solver takes the "
        "hip and knee joints as correspondences too (a wrist near the performer's joint is "
        "placed as near Lucy's, scaled), estimates the performer's knees with Lucy's knee "
        "rule, plants a foot from its unfiltered ankle and lowers the hips (up to 15% of "
        "the leg) to keep a planted foot within reach; those choices were made on the "
        "held-out clips below, never on the scored ones. Issue 10's goal: "
        f"joint gap under {cm(GOAL_GAP_M)} cm, planted slide under "
        f"{GOAL_SLIDE_M * 1000:g} mm per frame.",
        "",
        "| clip | contact | landmarks | scale | frames | performer | Lucy, tables | joint gap, "
        "tables | landmark gap, tables | joint gap, naive | goal |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    foot_lines = [
        "",
        f"Walking on real captures (mm per frame at {BAKE_FPS:g} frames/s) at the frames "
        "where the performer's foot is planted (its ankle within 3 cm of its standing "
        "height and slower than 0.25 m/s, both for a 1.70 m performer and scaled to its "
        "stature): the largest and mean horizontal slide of Lucy's sole landmark and of "
        "her ankle (the point the planter holds), the performer's own sole scaled to Lucy "
        "(a foot pivoting on the floor moves its sole), and the lowest foot point (cm).",
        "",
        "| clip | scale | planted frames | sole max, tables | sole mean, tables | ankle max, "
        "tables | ankle mean, tables | sole max, naive | sole mean, naive | performer's sole "
        "max, scaled | lowest, tables | lowest, naive | goal (ankle max) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    met: dict[str, list[str]] = {"yes": [], "no": []}
    for relative, what, pairs, fraction in CONTACT_CLIPS:
        path = MOCAP / relative
        if not path.exists():
            lines.append(f"| {relative} | {what} | (clip not found under {MOCAP}) |" + " |" * 8)
            continue
        base = open_performer(f"bvh://{path}").scale
        for k in SCALES:
            performer = open_performer(f"bvh://{path}?scale={base * k}")
            times = np.arange(0.0, performer.duration_s, 1.0 / BAKE_FPS)
            samples = performer.sample(times)
            truth = performer.ground_truth(times)
            plain = PerformerProfile.from_dict(performer.calibration())
            ratio = lucy.height / plain.height
            tables = Retargeter(plain, lucy).solve(samples)
            naive = NaiveRetargeter(plain, lucy).solve(samples)
            for pair in pairs:
                a, b, la, lb = pair
                own = np.linalg.norm(truth.joints[a] - truth.joints[b], axis=-1)
                contact = own < fraction * plain.height
                label = f"{a}~{b}"
                if not contact.any():
                    lines.append(f"| {relative} | {label} | skeleton | {k:g} | 0 |" + " |" * 6)
                    continue
                own_lm = landmark_distance(plain, samples, lucy, la, lb)
                lucy_d, t_gap, t_lm = _score(tables, lucy, pair, own, own_lm, ratio, contact)
                _, n_gap, _ = _score(naive, lucy, pair, own, own_lm, ratio, contact)
                met["yes" if t_gap < GOAL_GAP_M else "no"].append(f"{relative} {label} {k:g}x")
                lines.append(
                    f"| {relative} | {label} | skeleton | {k:g} | {int(contact.sum())} "
                    f"| {cm(own[contact].mean() * ratio)} | {cm(lucy_d)} | {cm(t_gap)} "
                    f"| {cm(t_lm)} | {cm(n_gap)} | {'yes' if t_gap < GOAL_GAP_M else 'no'} |"
                )
                parts = episodes(contact, BAKE_FPS)
                if lb.startswith("LM-palm"):
                    continue
                if len(parts) < 2:
                    lines.append(
                        f"| {relative} | {label} | touched on other episodes | {k:g} | "
                        f"{int(contact.sum())} | (one episode only: nothing to calibrate "
                        "on) |" + " |" * 5
                    )
                    continue
                scored = {"lucy": [], "gap": [], "lm": [], "perf": [], "n": []}
                for i, scored_frames in enumerate(parts):
                    others = np.any([m for j, m in enumerate(parts) if j != i], axis=0)
                    profile = touched_on(plain, samples, lucy, lb, la[-1], others)
                    pose = Retargeter(profile, lucy).solve(samples)
                    lm_own = landmark_distance(profile, samples, lucy, la, lb)
                    d, gap, lm_gap = _score(pose, lucy, pair, own, lm_own, ratio, scored_frames)
                    count = int(scored_frames.sum())
                    scored["lucy"].append(d * count)
                    scored["gap"].append(gap * count)
                    scored["lm"].append(lm_gap * count)
                    scored["perf"].append(own[scored_frames].mean() * ratio * count)
                    scored["n"].append(count)
                total = sum(scored["n"])
                mean = {key: sum(v) / total for key, v in scored.items() if key != "n"}
                lines.append(
                    f"| {relative} | {label} | touched on other episodes ({len(parts)}) "
                    f"| {k:g} | {total} | {cm(mean['perf'])} | {cm(mean['lucy'])} "
                    f"| {cm(mean['gap'])} | {cm(mean['lm'])} | | "
                    f"{'yes' if mean['gap'] < GOAL_GAP_M else 'no'} |"
                )
    held_out_heading = [
        "",
        "Held-out clips (never scored against the goal; the solver's choices were made on "
        "them: the performer's knee rule and the cap on lowering the hips for reach), at "
        "real size, same columns:",
        "",
        foot_lines[-2],
        foot_lines[-1],
    ]
    for relative in (*WALK_CLIPS, *HELD_OUT_CLIPS):
        if relative == HELD_OUT_CLIPS[0]:
            foot_lines += held_out_heading
        held_out = relative in HELD_OUT_CLIPS
        path = MOCAP / relative
        if not path.exists():
            foot_lines.append(f"| {relative} | (clip not found under {MOCAP}) |" + " |" * 8)
            continue
        base = open_performer(f"bvh://{path}").scale
        for k in (1.0,) if held_out else SCALES:
            performer = open_performer(f"bvh://{path}?scale={base * k}")
            times = np.arange(0.0, performer.duration_s, 1.0 / BAKE_FPS)
            samples = performer.sample(times)
            truth = performer.ground_truth(times)
            profile = PerformerProfile.from_dict(performer.calibration())
            tables, naive = solve_both(profile, lucy, samples)
            planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
            held = planted[1:] & planted[:-1]

            def soles(pose):
                lm = pose.landmarks(("LM-sole.L", "LM-sole.R"))
                return np.stack((lm["LM-sole.L"], lm["LM-sole.R"]), 1)

            feet = [lucy.roles["foot.L"], lucy.roles["foot.R"]]
            t_sole = _slide(soles(tables), held)
            t_ankle = _slide(tables.bone_heads()[:, feet], held)
            n_sole = _slide(soles(naive), held)
            own = np.stack((truth.landmarks["LM-sole.L"], truth.landmarks["LM-sole.R"]), 1)
            own_sole = _slide(own * (lucy.height / profile.height), held)
            row = [relative, f"{k:g}", str(int(planted.any(axis=1).sum()))]
            row += [*t_sole[:2], *t_ankle[:2], *n_sole[:2], own_sole[0]]
            row += [cm(metrics.lowest_foot_point(tables)), cm(metrics.lowest_foot_point(naive))]
            row.append("yes" if t_ankle[2] < GOAL_SLIDE_M else "no")
            if not held_out:
                met["yes" if t_ankle[2] < GOAL_SLIDE_M else "no"].append(f"{relative} feet {k:g}x")
            foot_lines.append("| " + " | ".join(row) + " |")
    summary = [
        "",
        "Issue 10's goal on the plain product path (skeleton landmarks; joint gap under "
        f"{cm(GOAL_GAP_M)} cm, planted ankle under {GOAL_SLIDE_M * 1000:g} mm per frame): "
        f"met for {', '.join(met['yes']) or 'none'}; **not met** for "
        f"{', '.join(met['no']) or 'none'}.",
    ]
    return lines + foot_lines + summary + [""]


def speed(lucy) -> list[str]:
    performer = open_performer("sim://calisthenics?height=1.7&seed=1")
    profile = PerformerProfile.from_dict(performer.calibration())
    times = np.arange(18000) / performer.rate_hz
    take = SensorSamples.coerce(performer.sample(times))
    lines = [
        "## Speed",
        "",
        f"Machine: {platform.machine()}, {platform.processor() or 'CPU'}, Python "
        f"{platform.python_version()}, numpy {np.__version__}; a shared 2-core build machine "
        "(other jobs running), so take the numbers as upper bounds. Targets from issue 3: "
        "one frame under 0.3 ms median, 18,000 frames under 1 s. A single frame (N = 1) runs "
        "the solvers' float path (`addon/core/solver/live.py`), a take the vectorised numpy one; "
        "tests check they agree to 1e-9. Live median over frames 50-599 of the take, each "
        "solved alone in order.",
        "",
        "| solver | one live frame, median (ms) | 18,000 frames (s), best of 3 |",
        "|---|---|---|",
    ]
    for name, method in (("tables", Retargeter), ("naive", NaiveRetargeter)):
        bake = []
        for _ in range(3):
            solver = method(profile, lucy)
            start = time.perf_counter()
            solver.solve(take)
            bake.append(time.perf_counter() - start)
        solver = method(profile, lucy)
        frames = []
        for i in range(600):
            one = SensorSamples(
                take.times_s[i : i + 1],
                take.positions[i : i + 1],
                take.orientations[i : i + 1],
                take.valid[i : i + 1],
                take.strain[i : i + 1],
            )
            start = time.perf_counter()
            solver.solve(one)
            frames.append(time.perf_counter() - start)
        lines.append(f"| {name} | {np.median(frames[50:]) * 1000:.2f} | {min(bake):.2f} |")
    return [*lines, ""]


def main() -> int:
    lucy = Character.from_layout(LUCY_LAYOUT)
    sim_lines, worst = simulated(lucy)
    text = [
        "# Retargeting quality: correspondence tables against the naive baseline",
        "",
        "Generated by `bench/retarget_quality.py` (do not edit by hand). *Tables* is "
        "`addon/core/retarget.Retargeter` (normalised correspondence tables with default "
        "rows, contact refinement, leg-ratio root, planted feet); *naive* is "
        "`NaiveRetargeter` (the performer's own joint angles, from two-bone IK with the "
        "performer's segment lengths, copied onto Lucy; root scaled by the height ratio).",
        "",
        "Bounds from issue 3 on simulated performers: contact error < 2 cm, palm spread "
        "across performers < 2 cm RMS, planted slide < 0.5 cm per frame, no foot below the "
        "floor, turning drift < 1 cm. Worst values here (tables): contact "
        f"{cm(worst['contact'])} cm, spread {cm(worst['spread'])} cm, slide "
        f"{cm(worst['slide'])} cm, lowest foot point {cm(worst['lowest'])} cm, drift "
        f"{cm(worst['drift'])} cm.",
        "",
        *sim_lines,
        *real_clips(lucy),
        *speed(lucy),
    ]
    OUT.write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
