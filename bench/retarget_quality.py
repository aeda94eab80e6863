"""Retargeting quality and speed: correspondence tables against the naive baseline.

Writes ``docs/retarget-quality.md``: per simulated performer (1.55, 1.70, 1.90 m, with
different limb ratios) and per real CMU capture (``../shared/data/mocap``), the contact
error at the performer's own contact frames, the spread of Lucy's palms across
performers, planted-foot slide, the lowest foot point and the turning drift; then the
solver's speed (one live frame, median; a whole 18,000-frame take).

Run: ``.venv/bin/python bench/retarget_quality.py`` (``make bench``). Real clips are
skipped, with a note in the table, when ``../shared/data`` is absent.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from lucy_live.addon.core import metrics
from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile, refine_landmark
from lucy_live.addon.core.retarget import NaiveRetargeter, Retargeter
from lucy_live.addon.core.solver import batch
from lucy_live.body import SensorSamples
from lucy_live.bridge.performers import open_performer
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

# Real clips: (file, contact pairs, walking?). Contacts are the performer's own frames.
CLIPS = (
    ("cmu_daz/14_17.bvh", ("LM-palm.L~LM-palm.R",), False, "claps"),
    ("cmu_daz/14_05.bvh", ("LM-palm.L~LM-face",), False, "left hand to the mouth"),
    ("cmu_daz/14_32.bvh", ("LM-palm.L~LM-knee.L", "LM-palm.R~LM-knee.R"), False, "hands on knees"),
    ("cmu_max/131_01.bvh", ("LM-palm.L~LM-hip.L",), True, "hand on hip, walk"),
    ("cmu_daz/16_15.bvh", (), True, "walk"),
)
PALM_CONTACT_M = 0.05  # palms this close count as touching (wrists < 6 cm, SOURCES.md)
TOUCH_CONTACT_M = 0.05  # a palm this close to a (touch-calibrated) landmark touches it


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


def touch_calibrated(performer, profile: PerformerProfile, lucy, times, pairs):
    """Move each landmark a hand touches in this take to where the palm is at the take's
    closest approach: the CMU takes carry no calibration touches, so the take's own
    clearest touch stands in for one (a live session would capture it once, up front)."""
    truth = performer.ground_truth(times)
    frames = SensorSamples.coerce(performer.sample(times))
    probe = Retargeter(profile, lucy)
    seg_q, points = batch.segments(probe.plan, probe.state, frames)
    legs, thigh_q = batch.performer_legs(probe.plan, seg_q, points)
    segment_pose = {
        "head": (points[:, 2], seg_q[:, 2]),
        "pelvis": (points[:, 0], seg_q[:, 0]),
        "chest": (points[:, 1], seg_q[:, 1]),
        "thigh.L": (legs.root[:, 0], thigh_q[:, 0]),
        "thigh.R": (legs.root[:, 1], thigh_q[:, 1]),
    }
    for pair in pairs:
        palm, landmark = pair.split("~")
        if landmark.startswith("LM-palm"):
            continue
        distance = np.linalg.norm(truth.landmarks[palm] - truth.landmarks[landmark], axis=-1)
        best = int(np.argmin(distance))
        at = slice(best, best + 1)
        segment = profile.landmarks[landmark][0]
        origin, orientation = segment_pose[segment]
        one = SensorSamples(
            frames.times_s[at],
            frames.positions[at],
            frames.orientations[at],
            frames.valid[at],
            frames.strain[at],
        )
        profile = refine_landmark(profile, landmark, palm[-1], one, (origin[at], orientation[at]))
    return profile


def performer_distance(profile, performer, times, pair, lucy):
    """The performer's own palm-to-landmark distance per frame with ``profile``'s landmarks."""
    from lucy_live.addon.core import quaternions as quat

    frames = SensorSamples.coerce(performer.sample(times))
    probe = Retargeter(profile, lucy)
    seg_q, points = batch.segments(probe.plan, probe.state, frames)
    legs, thigh_q = batch.performer_legs(probe.plan, seg_q, points)
    origin = {
        "head": (points[:, 2], seg_q[:, 2]),
        "pelvis": (points[:, 0], seg_q[:, 0]),
        "chest": (points[:, 1], seg_q[:, 1]),
        "thigh.L": (legs.root[:, 0], thigh_q[:, 0]),
        "thigh.R": (legs.root[:, 1], thigh_q[:, 1]),
        "hand.L": (points[:, 3], seg_q[:, 3]),
        "hand.R": (points[:, 4], seg_q[:, 4]),
    }

    def position(name):
        segment, offset = profile.landmarks[name]
        o, q = origin[segment]
        return o + quat.rotate(q, offset)

    a, b = pair.split("~")
    return np.linalg.norm(position(a) - position(b), axis=-1)


def real_clips(lucy) -> list[str]:
    lines = [
        "## Real captures (CMU, `../shared/data/mocap`)",
        "",
        "Played through `bvh://` virtual sensors (no added noise; frame 1 dropped where it "
        "is a T or rest pose), calibrated from each skeleton. Contact frames are the "
        f"performer's own: palms closer than {cm(PALM_CONTACT_M)} cm, or a palm within "
        f"{cm(TOUCH_CONTACT_M)} cm of a landmark after that landmark was touch-calibrated at "
        "the take's closest approach (the takes have no calibration touches). 'performer' "
        "is the performer's own mean distance at those frames, scaled by Lucy's height "
        "ratio: what a perfect retarget would give.",
        "",
        "| clip | what | contact | frames | performer | tables | naive |",
        "|---|---|---|---|---|---|---|",
    ]
    foot_lines = [
        "",
        "Walking on real captures (cm): largest and mean slide of a planted sole per frame "
        "(planted: the performer's ankle within 3 cm of its standing height and slower "
        "than 0.25 m/s), and the lowest foot point.",
        "",
        "| clip | planted frames | slide max, tables | mean, tables | max, naive | mean, naive "
        "| lowest, tables | lowest, naive |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for relative, pairs, walking, what in CLIPS:
        path = MOCAP / relative
        if not path.exists():
            lines.append(f"| {relative} | {what} | (clip not found under {MOCAP}) | | | | |")
            continue
        performer = open_performer(f"bvh://{path}")
        times = performer.frame_times()
        profile = PerformerProfile.from_dict(performer.calibration())
        profile = touch_calibrated(performer, profile, lucy, times, pairs)
        samples = performer.sample(times)
        tables, naive = solve_both(profile, lucy, samples)
        ratio = lucy.height / profile.height
        t_lm, n_lm = tables.landmarks(), naive.landmarks()
        for pair in pairs:
            own = performer_distance(profile, performer, times, pair, lucy)
            limit = PALM_CONTACT_M if pair.count("LM-palm") == 2 else TOUCH_CONTACT_M
            frames = own < limit
            if not frames.any():
                lines.append(f"| {relative} | {what} | {pair} | 0 | | | |")
                continue
            a, b = pair.split("~")
            t_d = np.linalg.norm(t_lm[a] - t_lm[b], axis=-1)[frames].mean()
            n_d = np.linalg.norm(n_lm[a] - n_lm[b], axis=-1)[frames].mean()
            lines.append(
                f"| {relative} | {what} | {pair} | {int(frames.sum())} "
                f"| {cm(own[frames].mean() * ratio)} | {cm(t_d)} | {cm(n_d)} |"
            )
        if walking:
            truth = performer.ground_truth(times)
            planted = np.stack((truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1)
            row = [relative, str(int(planted.any(axis=1).sum()))]
            for pose in (tables, naive):
                soles = pose.landmarks(("LM-sole.L", "LM-sole.R"))
                both = np.stack((soles["LM-sole.L"], soles["LM-sole.R"]), 1)
                step = np.linalg.norm(np.diff(both[..., :2], axis=0), axis=-1)
                held = planted[1:] & planted[:-1]
                row += [cm(step[held].max()), cm(step[held].mean())]
            row += [cm(metrics.lowest_foot_point(tables)), cm(metrics.lowest_foot_point(naive))]
            foot_lines.append("| " + " | ".join(row) + " |")
    return lines + foot_lines + [""]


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
