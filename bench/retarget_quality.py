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
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lucy_live.addon.core.character import Character
from lucy_live.addon.core.profile import PerformerProfile
from lucy_live.addon.core.retarget import (
    TOUCH_LANDMARKS,
    NaiveRetargeter,
    Retargeter,
    RetargetOptions,
)
from lucy_live.bench import mocap_clips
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

# Real clips, each in one set: ``tune`` (the solver's constants may be chosen on it) or
# ``score`` (only scored against the goals). The shared clips (``../shared/data/mocap``)
# keep the roles they had: the walks of 14_14, 14_07, 13_14, 14_05 and 14_17 chose the
# knee rule and the reach drop's cap (issue 10); 131_01, 16_15, 14_32 and 14_17's claps
# were only scored. More clips (issue 23) come from ``bench/data/mocap/clips.json``
# (``bench/mocap_clips.py``; its SOURCES.md says why each is in its set).
# A contact: (kind, the performer's wrist, the joint it nears, fraction): the
# performer's own joint distance under ``fraction`` x stature, set once from SOURCES.md's
# descriptions of the clips (claps: wrists < 6 cm; hand on hip and hands on knees: wrist
# about 7 cm from the joint), never from the scores below.
SHARED_CLIPS = (
    (
        "cmu_daz/14_17.bvh",
        "score",
        (("claps", "wrist.L", "wrist.R", 0.045),),
        False,
    ),
    (
        "cmu_max/131_01.bvh",
        "score",
        (
            ("hand on hip", "wrist.L", "hip.L", 0.055),
            ("hand on hip", "wrist.R", "hip.R", 0.055),
        ),
        True,
    ),
    (
        "cmu_daz/14_32.bvh",
        "score",
        (
            ("hand on knee", "wrist.L", "knee.L", 0.055),
            ("hand on knee", "wrist.R", "knee.R", 0.055),
        ),
        False,
    ),
    ("cmu_daz/16_15.bvh", "score", (), True),
    ("cmu_max/14_14.bvh", "tune", (), True),
    ("cmu_daz/14_07.bvh", "tune", (), True),
    ("cmu_daz/13_14.bvh", "tune", (), True),
    ("cmu_daz/14_05.bvh", "tune", (), True),
)
SCALES = (0.8, 1.0, 1.25)  # a child-sized performer, real size, a tall one (issue 23)
BAKE_FPS = 30.0  # the scene rate `lucy bake` resamples a take to
GOAL_CONTACT_M = 0.010  # issue 23: |Lucy's gap - the perfect copy's| within 1.0 cm
GOAL_SLIDE_M = 0.001  # planted ankle under 1 mm per frame at 30 frames/s
GOAL_LOWEST_M = -0.005  # no foot point more than 5 mm below the floor
GOAL_PENETRATION_M = 0.010  # no hand or forearm deeper than 1 cm inside Lucy's body
PENETRATION_SHOWN_M = 0.005  # frames deeper than this are counted as "going through"
CHARACTER_JOINT = {
    "wrist.L": "hand.L",
    "wrist.R": "hand.R",
    "hip.L": "thigh.L",
    "hip.R": "thigh.R",
    "knee.L": "shin.L",
    "knee.R": "shin.R",
    "elbow.L": "forearm.L",
    "elbow.R": "forearm.R",
    "shoulder.L": "upper_arm.L",
    "shoulder.R": "upper_arm.R",
    "head": "head",
    "neck": "neck",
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


@dataclass(frozen=True)
class Contact:
    """A contact of a real clip: the performer's ``joint`` (its wrist) near ``touched``
    (a joint of the performer, or ``""``: a surface only), for the palm landmark
    ``palm``. Frames: the joints' own distance under ``fraction`` x stature, or the
    episodes ``spans_s`` (seconds from the file's start, from the clip's SOURCES.md)."""

    kind: str
    joint: str
    touched: str
    palm: str
    fraction: float | None = None
    spans_s: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class RealClip:
    label: str
    path: Path
    split: str  # "tune" or "score"
    contacts: tuple[Contact, ...]
    walk: bool


JOINT_BORNE = ("wrist", "hip", "knee")  # contacts judged between the joints (issue 10)


HAND_CONTACTS = {"clap": "claps", "hand_on_hip": "hand on hip", "hand_on_knee": "hand on knee"}
WALK_KINDS = ("walk", "jog")  # kinds of bench/data/mocap/clips.json scored as walks


def episode_seconds(contact: Contact) -> str:
    """The contact's episodes as seconds from the file's start (``1.2-1.9``), or
    ``whole clip`` for a contact found by distance over the whole clip."""
    if not contact.spans_s:
        return "whole clip"
    return ", ".join(f"{start:.1f}-{end:.1f}" for start, end in contact.spans_s)


def contact_pair(contact: Contact) -> str:
    """The joints a contact is judged between (``wrist.L~hip.L``; ``~surface`` for a
    touch judged against the landmark the palm is nearest)."""
    return f"{contact.joint}~{contact.touched or 'surface'}"


def palm_of(wrist: str) -> str:
    """The palm landmark of a performer's wrist joint (``wrist.L`` -> ``LM-palm.L``)."""
    return f"LM-palm.{wrist[-1]}"


def real_clip_list() -> list[RealClip]:
    """The shared clips (as they were used before) and the manifest's
    (``bench/mocap_clips.py``), in that order; a manifest episode's rows become its
    performance seconds (the dropped T-pose row accounted for)."""
    clips = [
        RealClip(
            relative,
            MOCAP / relative,
            split,
            tuple(Contact(kind, a, b, palm_of(a), fraction) for kind, a, b, fraction in pairs),
            walk,
        )
        for relative, split, pairs, walk in SHARED_CLIPS
    ]
    if not mocap_clips.MANIFEST.exists():
        return clips
    for clip in mocap_clips.load_manifest().clips:
        performer = mocap_clips.open_clip(clip)
        contacts = []
        for episode in clip.episodes:
            if episode.kind not in HAND_CONTACTS or len(episode.joints) != 2:
                continue  # sitting is a posture, not a hand's contact
            frames = mocap_clips.frames_of(performer, episode.rows)
            span = (frames[0] / performer.rate_hz, frames[-1] / performer.rate_hz)
            joint, touched = episode.joints
            kind = HAND_CONTACTS[episode.kind]
            contacts.append(Contact(kind, joint, touched, palm_of(joint), None, (span,)))
        walk = any(kind.startswith(WALK_KINDS) for kind in clip.kinds)
        label = f"bench/data/mocap/{clip.path}"
        clips.append(RealClip(label, clip.file, clip.set, tuple(contacts), walk))
    return clips


def lucy_character() -> Character:
    """Lucy as the product sees her: her layout with the body volumes her bone meshes give
    (``rigs/bone_meshes.py``, what the Blender adapter reads off her rig): ribcage, lumbar
    spine, pelvis and femurs (``Character.with_body``)."""
    from lucy_live.rigs.bone_meshes import build_bone_meshes

    parts = {name: mesh.vertex_array() for name, mesh in build_bone_meshes(LUCY_LAYOUT).items()}
    return Character.from_layout(LUCY_LAYOUT).with_body(parts)


def contact_frames(contact: Contact, truth, stature: float) -> np.ndarray:
    """The performer's own contact frames (N,) bool."""
    if contact.spans_s:
        times = truth.times_s
        return np.any([(times >= a) & (times <= b) for a, b in contact.spans_s], axis=0)
    other = truth.joints[contact.touched]
    own = np.linalg.norm(truth.joints[contact.joint] - other, axis=-1)
    return own < contact.fraction * stature


def nearest_landmark(truth, palm: str, frames: np.ndarray) -> str:
    """The landmark the performer's ``palm`` is nearest over ``frames`` by its own
    geometry (the touch landmarks and the other palm): what was touched."""
    other = "LM-palm.R" if palm.endswith("L") else "LM-palm.L"
    names = [n for n in (*TOUCH_LANDMARKS, other) if n in truth.landmarks]
    gaps = [
        np.linalg.norm(truth.landmarks[n] - truth.landmarks[palm], axis=-1)[frames].mean()
        for n in names
    ]
    return names[int(np.argmin(gaps))]


def contact_gap(pose, lucy, truth, contact: Contact, touched_lm: str, ratio: float, frames):
    """(the perfect copy's distance, Lucy's, |Lucy's - perfect|) means at ``frames``,
    metres: between the joints for a joint-borne contact (wrist to wrist, hip or knee
    joint), else between the palm and the landmark the performer touched."""
    joint_borne = contact.touched.split(".")[0] in JOINT_BORNE
    if joint_borne:
        own = np.linalg.norm(truth.joints[contact.joint] - truth.joints[contact.touched], axis=-1)
        heads = pose.bone_heads()
        ia = lucy.roles[CHARACTER_JOINT[contact.joint]]
        ib = lucy.roles[CHARACTER_JOINT[contact.touched]]
        hers = np.linalg.norm(heads[:, ia] - heads[:, ib], axis=-1)
    else:
        own = np.linalg.norm(truth.landmarks[contact.palm] - truth.landmarks[touched_lm], axis=-1)
        lms = pose.landmarks((contact.palm, touched_lm))
        hers = np.linalg.norm(lms[contact.palm] - lms[touched_lm], axis=-1)
    perfect = own * ratio
    return perfect[frames].mean(), hers[frames].mean(), np.abs(hers - perfect)[frames].mean()


def _ankle_slide(points: np.ndarray, held: np.ndarray) -> tuple[float, float]:
    """Largest and mean horizontal step (metres) of ``points`` (N, F, 3) at ``held``
    (N-1, F)."""
    step = np.linalg.norm(np.diff(points[..., :2], axis=0), axis=-1)[held]
    return (float(step.max()), float(step.mean())) if step.size else (0.0, 0.0)


def walking_speed(truth) -> float:
    """The performer's walking speed (m/s): the waist's horizontal travel over the clip,
    over the best second (a walk from standing reaches its pace in the middle)."""
    waist = truth.joints["waist"][:, :2]
    step = np.linalg.norm(np.diff(waist, axis=0), axis=-1) * BAKE_FPS
    window = int(BAKE_FPS)
    if len(step) < window:
        return float(step.mean()) if len(step) else 0.0
    return float(np.convolve(step, np.ones(window) / window, "valid").max())


def played(url: str):
    """A clip as the product plays it: (times (N,) s at :data:`BAKE_FPS`, the sensor
    samples there, the performer's own ground truth, the profile the take carries)."""
    performer = open_performer(url)
    times = np.arange(0.0, performer.duration_s, 1.0 / BAKE_FPS)
    profile = PerformerProfile.from_dict(performer.calibration())
    return times, performer.sample(times), performer.ground_truth(times), profile


def anchor_question(lucy) -> list[str]:
    """The open question of issue 10, measured both ways on the tune clips only: a touch
    near the hip or knee joint placed by the joint (Lucy's wrist at her joint plus the
    performer's offset, scaled) or by the surface landmark alone."""
    rows = []
    volumes = lucy.body_volumes
    for clip in real_clip_list():
        if clip.split != "tune" or not clip.contacts or not clip.path.exists():
            continue
        _times, samples, truth, profile = played(f"bvh://{clip.path}")
        ratio = lucy.height / profile.height
        for anchors in (True, False):
            options = RetargetOptions(touch_joint_anchors=anchors)
            pose = Retargeter(profile, lucy, options=options).solve(samples)
            depth = metrics.penetration_depths(pose, volumes)
            for contact in clip.contacts:
                frames = contact_frames(contact, truth, profile.height)
                if not frames.any():
                    continue
                touched = nearest_landmark(truth, contact.palm, frames)
                _, _, joint_gap = contact_gap(pose, lucy, truth, contact, touched, ratio, frames)
                surface = replace(contact, touched="")
                lm = touched if touched.startswith("LM-") else contact.palm
                _, _, lm_gap = contact_gap(pose, lucy, truth, surface, lm, ratio, frames)
                way = "joint anchors" if anchors else "surface landmarks only"
                rows.append(
                    f"| {clip.label} | {contact_pair(contact)} | {way} | {touched} "
                    f"| {cm(joint_gap)} | {cm(lm_gap)} | {cm(depth[frames].max())} |"
                )
    return [
        "### The open question: a touch near a joint, placed by the joint or by the surface?",
        "",
        "Measured on the tune clips only, both ways (`RetargetOptions.touch_joint_anchors`): "
        "the gap between the joints and between the palm and the landmark the performer "
        "touched (both |Lucy - perfect|, cm), and the deepest hand or forearm point inside "
        "Lucy's body at the contact frames (cm).",
        "",
        "| clip | pair | placed by | touched | joint gap | landmark gap | deepest inside |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def real_clips(lucy) -> list[str]:
    """The real-capture section: contacts, walks and self-penetration on every clip of
    :func:`real_clip_list` at each of :data:`SCALES`."""
    volumes = lucy.body_volumes
    contact_rows, spread_rows, walk_rows, depth_rows, missing = [], [], [], [], []
    no_frames: set[str] = set()
    verdicts: dict[tuple[str, str], dict[str, list[str]]] = {}

    def verdict(ok: bool, criterion: str, clip: RealClip, scale: float) -> str:
        if clip.split == "score":
            key = (criterion, clip.label)
            verdicts.setdefault(key, {"met": [], "not met": []})
            verdicts[key]["met" if ok else "not met"].append(f"{scale:g}x")
        return "yes" if ok else "**no**"

    for clip in real_clip_list():
        if not clip.path.exists():
            missing.append(f"{clip.label} (not found: {clip.path})")
            continue
        base = open_performer(f"bvh://{clip.path}").scale
        gaps_by_scale: dict[tuple, list[float]] = {}
        for k in SCALES:
            times, samples, truth, profile = played(f"bvh://{clip.path}?scale={base * k}")
            ratio = lucy.height / profile.height
            tables, naive = solve_both(profile, lucy, samples)
            touching = np.zeros(len(times), bool)
            for index, contact in enumerate(clip.contacts):
                frames = contact_frames(contact, truth, profile.height)
                pair = contact_pair(contact)
                if not frames.any():
                    no_frames.add(f"{clip.label} {pair}")
                    continue
                touching |= frames
                touched = nearest_landmark(truth, contact.palm, frames)
                perfect, hers, t_gap = contact_gap(
                    tables, lucy, truth, contact, touched, ratio, frames
                )
                _, _, n_gap = contact_gap(naive, lucy, truth, contact, touched, ratio, frames)
                gaps_by_scale.setdefault(index, []).append(t_gap)
                ok = verdict(t_gap <= GOAL_CONTACT_M, f"contact {pair}", clip, k)
                contact_rows.append(
                    f"| {clip.label} | {clip.split} | {contact.kind} | {pair} "
                    f"| {episode_seconds(contact)} | {k:g} | {int(frames.sum())} | {touched} "
                    f"| {cm(perfect)} | {cm(hers)} "
                    f"| {cm(t_gap)} | {cm(n_gap)} | {ok} |"
                )
            t_depth = metrics.penetration_depths(tables, volumes)
            n_depth = metrics.penetration_depths(naive, volumes)
            cells = []
            for where in (touching, ~touching):
                if where.any():
                    cells += [
                        cm(t_depth[where].max()),
                        f"{100 * (t_depth[where] > PENETRATION_SHOWN_M).mean():.1f}",
                    ]
                else:
                    cells += ["", ""]
            ok = verdict(t_depth.max() <= GOAL_PENETRATION_M, "penetration", clip, k)
            depth_rows.append(
                f"| {clip.label} | {clip.split} | {k:g} | "
                + " | ".join(cells)
                + f" | {cm(n_depth.max())} "
                + f"| {100 * (n_depth > PENETRATION_SHOWN_M).mean():.1f} | {ok} |"
            )
            if clip.walk:
                planted = np.stack(
                    (truth.contacts["foot.L~floor"], truth.contacts["foot.R~floor"]), 1
                )
                held = planted[1:] & planted[:-1]
                feet = [lucy.roles["foot.L"], lucy.roles["foot.R"]]
                t_max, t_mean = _ankle_slide(tables.bone_heads()[:, feet], held)
                n_max, _ = _ankle_slide(naive.bone_heads()[:, feet], held)
                own = np.stack((truth.joints["ankle.L"], truth.joints["ankle.R"]), 1) * ratio
                o_max, _ = _ankle_slide(own, held)
                t_low, n_low = metrics.lowest_foot_point(tables), metrics.lowest_foot_point(naive)
                if held.any():
                    ok_slide = verdict(t_max < GOAL_SLIDE_M, "planted-ankle slide", clip, k)
                else:
                    ok_slide = "(no planted frames)"
                ok_low = verdict(t_low >= GOAL_LOWEST_M, "lowest foot point", clip, k)
                walk_rows.append(
                    f"| {clip.label} | {clip.split} | {walking_speed(truth):.2f} | {k:g} "
                    f"| {int(held.any(axis=1).sum())} | {t_max * 1000:.1f} | {t_mean * 1000:.2f} "
                    f"| {n_max * 1000:.1f} | {o_max * 1000:.1f} | {ok_slide} | {cm(t_low)} "
                    f"| {cm(n_low)} | {ok_low} |"
                )
        for index, gaps in gaps_by_scale.items():
            contact = clip.contacts[index]
            spread_rows.append(
                f"| {clip.label} | {clip.split} | {contact.kind} | {contact_pair(contact)} "
                f"| {episode_seconds(contact)} | "
                + " | ".join(cm(g) for g in gaps)
                + f" | {cm(max(gaps) - min(gaps))} |"
            )
    scales = ", ".join(f"{k:g}x" for k in SCALES)
    lines = [
        "## Real captures (CMU)",
        "",
        "The plain product path: each clip played through `bvh://` virtual sensors (what "
        "`lucy-bridge record bvh://...` records; frame 1 dropped where it is a T or rest "
        f"pose), resampled to {BAKE_FPS:g} frames/s as `lucy bake` does, retargeted with the "
        "profile the take carries (derived from the skeleton: landmarks by the anatomical "
        "rule shared with the character, no touches), with the performer at "
        f"{scales} real size (`scale=` in the URL: a child-sized and a tall performer). "
        "Clips are from `../shared/data/mocap` and `bench/data/mocap` (provenance in each "
        "folder's SOURCES.md). **Sets**: `tune` clips are where the solver's constants were "
        "chosen (the knee rule and the reach drop's cap on 14_14, 14_07, 13_14, 14_05 and "
        "14_17's walking, issue 10; the new clips marked tune); `score` clips were never "
        "used to choose anything, and only they decide a goal. Issue 23's one constant, "
        "the touch's full-pull zone (`contact_full_within` 0.5), was chosen on 14_29's "
        "hands on hips and the tune clips' palm accelerations before a score clip ran. "
        "At stop 29 the body push spared touches (it faded with the touch's pull), a rule "
        "made after that constant made 131_01 (score) worse against the plain-cylinder "
        "volumes; with volumes that follow each part's profile (their station count chosen "
        "on the mesh geometry alone), pushing touches too was chosen on 14_29 (2.7 -> 0.1 "
        "cm inside the pelvis at its contacts, joint gap 0.5 -> 0.7 cm), and a variant that "
        "turns the hand about its wrist instead of moving it was rejected there (0.3 cm "
        "inside, joint gap 0.9 cm). Lucy is driven with the body volumes "
        "her bone meshes give, as her rig in Blender does. The takes held out for "
        "independent checks (CMU 14_19, 14_30, 14_04, 131_02, 131_03, 05_01) are not here.",
        "",
        "### Contacts: |Lucy's gap - the perfect copy's| (cm)",
        "",
        "At the performer's own contact frames (the joints' distance under a fraction of "
        "the stature fixed from SOURCES.md, or the episodes SOURCES.md lists). 'touched' is "
        "the landmark the performer's palm is nearest by its own geometry. A joint-borne "
        "contact (wrist to wrist, to the hip or knee joint) is judged between the joints; "
        "any other between Lucy's palm and the touched landmark. 'perfect' is the "
        "performer's own distance scaled by the height ratio (what a perfect geometric "
        "copy gives), 'Lucy' hers; the gap is the mean of |Lucy - perfect| over the frames "
        f"(a contact landing nearer than the performer's counts too). Goal: within "
        f"{cm(GOAL_CONTACT_M)} cm.",
        "",
        "| clip | set | contact | pair | when (s) | scale | frames | touched | perfect | Lucy "
        "| gap, tables | gap, naive | goal |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *contact_rows,
        "",
        f"Spread across body sizes (tables' gap at {scales}, cm, and max - min):",
        "",
        "| clip | set | contact | pair | when (s) | "
        + " | ".join(f"{k:g}x" for k in SCALES)
        + " | spread |",
        "|---|---|---|---|---|" + "---|" * len(SCALES) + "---|",
        *spread_rows,
        "",
        "### Walks: planted-ankle slide (mm per frame at 30 frames/s) and the lowest foot point "
        "(cm)",
        "",
        "At the frames where the performer's foot is planted (its ankle within 3 cm of its "
        "standing height and slower than 0.25 m/s, for a 1.70 m performer and scaled to "
        "its stature), the largest and mean horizontal step of Lucy's ankle, the naive "
        "baseline's largest, and the performer's own ankle scaled to Lucy (a foot rolling "
        "from heel to toe moves its ankle). Speed: the performer's waist over its fastest "
        "second. Lowest: the lowest heel, sole or toe point over the clip. Goals: slide "
        f"under {GOAL_SLIDE_M * 1000:g} mm, lowest no more than {-GOAL_LOWEST_M * 1000:g} mm "
        "below the floor.",
        "",
        "| clip | set | speed (m/s) | scale | planted frames | ankle max, tables | ankle mean, "
        "tables | ankle max, naive | performer's own ankle max | goal | lowest, tables | "
        "lowest, naive | goal |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *walk_rows,
        "",
        "### Self-penetration: how deep a hand or forearm goes inside Lucy's body (cm)",
        "",
        "Lucy's ribcage, lumbar spine, pelvis and femurs as elliptic cylinders fitted to "
        "her bone meshes, their semi-axes following each part's profile at up to eight "
        "stations (`common/body_volumes.fit_body_volume`, 90th percentile of each slice of "
        "the mesh; until stop 29 one cylinder per part, as wide as the widest slice all "
        "along, which counted the air beside Lucy's narrow pelvic floor as pelvis); "
        "the depth of the deepest palm, wrist or forearm-axis point inside any of them "
        "(`quality/metrics.penetration_depths`), at the clip's contact frames and "
        f"everywhere else, with the share of frames deeper than {cm(PENETRATION_SHOWN_M)} cm. "
        f"Goal: never deeper than {cm(GOAL_PENETRATION_M)} cm.",
        "",
        "| clip | set | scale | deepest at contacts | % frames, contacts | deepest elsewhere "
        "| % frames, elsewhere | deepest, naive | % frames, naive | goal |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *depth_rows,
        "",
        "### Goals, on the score set only",
        "",
        "| goal | clip | met at | not met at |",
        "|---|---|---|---|",
        *(
            f"| {criterion} | {label} | {', '.join(v['met']) or '-'} "
            f"| {', '.join(v['not met']) or '-'} |"
            for (criterion, label), v in sorted(verdicts.items())
        ),
    ]
    if no_frames:
        lines += ["", "No contact frames (not scored): " + ", ".join(sorted(no_frames)) + "."]
    if missing:
        lines += ["", "Clips not found (skipped): " + "; ".join(missing) + "."]
    return [*lines, ""]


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
    lucy = lucy_character()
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
        *anchor_question(lucy),
        *speed(lucy),
    ]
    OUT.write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
