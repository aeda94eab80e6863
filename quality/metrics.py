"""Quality metrics of a retargeted take (used by the tests and ``bench/retarget_quality``).

All distances in metres on the character; frames as in
:class:`lucy_live.addon.core.retarget.CharacterPose` (quaternions (w, x, y, z)).
Contacts are named ``"<landmark>~<landmark>"`` (e.g. ``"LM-palm.L~LM-face"``) and given
as (N,) bool arrays of the performer's own contact frames.
"""

from __future__ import annotations

import numpy as np

from ..common import rotation_arrays as quat


def contact_errors(pose, contacts: dict[str, np.ndarray]) -> dict[str, float]:
    """Mean distance between the character's two landmarks of each contact over its
    contact frames (metres); contacts without frames or with unknown landmarks are
    skipped. Floor contacts (``foot.L~floor``) are not landmark pairs and are skipped."""
    landmarks = pose.landmarks()
    out = {}
    for name, frames in contacts.items():
        a, _, b = name.partition("~")
        if a not in landmarks or b not in landmarks or not np.any(frames):
            continue
        distance = np.linalg.norm(landmarks[a] - landmarks[b], axis=-1)
        out[name] = float(distance[frames].mean())
    return out


def chest_relative(pose, names=("LM-palm.L", "LM-palm.R")) -> np.ndarray:
    """Landmarks (N, K, 3) in the character's chest frame, relative to the chest head."""
    c = pose.character
    chest = c.roles["chest"]
    heads = pose.bone_heads()
    landmarks = pose.landmarks(names)
    points = np.stack([landmarks[n] for n in names], axis=1)
    return quat.rotate_inverse(pose.rotations[:, chest, None], points - heads[:, chest, None])


def cross_performer_spread(poses) -> float:
    """RMS distance (metres) of each performer's chest-relative palms from the mean of all
    performers, over frames and both palms (poses must share their frame times)."""
    palms = np.stack([chest_relative(p) for p in poses])  # (P, N, 2, 3)
    deviation = palms - palms.mean(axis=0, keepdims=True)
    return float(np.sqrt(np.mean(np.sum(deviation * deviation, axis=-1))))


def foot_slide(pose, planted: np.ndarray) -> float:
    """Largest horizontal move (metres) of a sole between two consecutive frames in which
    the performer's foot is planted (``planted`` (N, 2) bool, feet L, R)."""
    landmarks = pose.landmarks(("LM-sole.L", "LM-sole.R"))
    soles = np.stack((landmarks["LM-sole.L"], landmarks["LM-sole.R"]), axis=1)
    step = np.linalg.norm(np.diff(soles[..., :2], axis=0), axis=-1)
    both = planted[1:] & planted[:-1]
    return float(step[both].max()) if np.any(both) else 0.0


def lowest_foot_point(pose) -> float:
    """The lowest Z (metres) of any heel, sole or toe point of the character."""
    c = pose.character
    heads = pose.bone_heads()
    lows = []
    for side in ("L", "R"):
        b = c.roles[f"foot.{side}"]
        points = c.foot_points(side)
        world = heads[:, b, None] + quat.rotate(pose.rotations[:, b, None], points)
        lows.append(world[..., 2].min())
    return float(min(lows))


def turning_drift(pose, frames: np.ndarray | None = None) -> float:
    """Largest distance (metres) of a palm from its mean chest-relative place."""
    palms = chest_relative(pose)
    if frames is not None:
        palms = palms[frames]
    return float(np.linalg.norm(palms - palms.mean(axis=0), axis=-1).max())


def largest_bend_jump(pose, limb: str = "arm") -> float:
    """Largest frame-to-frame change (radians) of the elbow (or knee) direction about the
    limb's root-to-tip axis: a flip shows as a jump near pi."""
    c = pose.character
    heads = pose.bone_heads()
    names = ("upper_arm", "forearm", "hand") if limb == "arm" else ("thigh", "shin", "foot")
    worst = 0.0
    for side in ("L", "R"):
        root, middle, end = (heads[:, c.roles[f"{n}.{side}"]] for n in names)
        axis = quat.unit(end - root)
        offset = middle - root
        bend = quat.unit(offset - np.sum(offset * axis, axis=-1, keepdims=True) * axis)
        cosine = np.clip(np.sum(bend[1:] * bend[:-1], axis=-1), -1.0, 1.0)
        if len(cosine):
            worst = max(worst, float(np.arccos(cosine).max()))
    return worst


# --- Self-contact: how deep a hand or forearm goes inside the character's own body -------

FOREARM_SAMPLES = (0.25, 0.5, 0.75, 1.0)
"""Where along the forearm (0: elbow, 1: wrist) its axis is tested for penetration; the
elbow itself is left out (a hanging arm's elbow rests against the ribs)."""


def penetration_depths(pose, volumes, sides=("L", "R")) -> np.ndarray:
    """How deep (N,) metres, at each frame, the deepest of the character's hand and forearm
    points goes inside any of ``volumes`` (:class:`..common.body_volumes.BodyVolume`, rest
    frame): each palm landmark, each wrist and :data:`FOREARM_SAMPLES` of each forearm's
    axis. A point is carried into each body bone's rest frame by that bone's pose
    (rotation relative to rest about its head), so the volume moves with the bone."""
    c = pose.character
    heads = pose.bone_heads()
    palms = pose.landmarks(tuple(f"LM-palm.{s}" for s in sides))
    points = []
    for side in sides:
        elbow = heads[:, c.roles[f"forearm.{side}"]]
        wrist = heads[:, c.roles[f"hand.{side}"]]
        points += [elbow + t * (wrist - elbow) for t in FOREARM_SAMPLES]
        points.append(palms[f"LM-palm.{side}"])
    limb = np.stack(points, axis=1)  # (N, P, 3)
    deepest = np.zeros(len(limb))
    for volume in volumes:
        b = c.bone_names.index(volume.bone)
        rest = quat.rotate_inverse(pose.rotations[:, b, None], limb - heads[:, b, None])
        rest = rest + c.rest_heads[b]
        deepest = np.maximum(deepest, volume.depth(rest).max(axis=1))
    return deepest
