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


def body_volume(vertices: np.ndarray, head, tail, x_axis, percentile: float = 90.0) -> dict:
    """A body part's volume as an elliptic cylinder along its bone's direction (rest frame,
    metres), from the part's rest mesh ``vertices`` (V, 3) and the bone's rest ``head``,
    ``tail`` and X axis. The cylinder spans the mesh along the bone (a ribcage reaches past
    its bone's head and tail) and its semi-axes are the ``percentile`` of the vertices'
    distances from the axis along X and along the third axis, as are its ends, so a few
    outlying vertices (a rib's tip, a spinous process) do not inflate it. Returns a dict
    with ``head`` (3,) the cylinder's start on the axis, ``axis`` (3,) unit, ``length``
    (m), ``basis`` (2, 3) and ``radii`` (2,) metres, all in the rest frame:
    :func:`penetration_depths` moves it with the bone."""
    head, tail = np.asarray(head, float), np.asarray(tail, float)
    axis = (tail - head) / np.linalg.norm(tail - head)
    e1 = np.asarray(x_axis, float) - np.dot(x_axis, axis) * axis
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    vertices = np.asarray(vertices, float)
    if len(vertices) == 0:
        raise ValueError("body_volume: the part has no vertices")
    centre = vertices.mean(axis=0)  # the cylinder's axis runs through the part's centroid
    rel = vertices - centre
    along = rel @ axis
    start, end = np.percentile(along, [100.0 - percentile, percentile])
    radii = np.array([np.percentile(np.abs(rel @ e), percentile) for e in (e1, e2)])
    return {
        "head": centre + axis * float(start),
        "axis": axis,
        "length": float(end - start),
        "basis": np.stack((e1, e2)),
        "radii": radii.astype(float),
    }


def _depth_in_volume(points_rest: np.ndarray, volume: dict) -> np.ndarray:
    """Depth (...,) metres of rest-frame points inside an elliptic cylinder (0 outside):
    the distance to its wall along the radial direction, or to the nearer end if that is
    nearer."""
    rel = points_rest - volume["head"]
    along = rel @ volume["axis"]
    a, b = (rel @ volume["basis"].T)[..., 0], (rel @ volume["basis"].T)[..., 1]
    ra, rb = volume["radii"]
    radial = np.hypot(a, b)
    rho = np.hypot(a / ra, b / rb)
    wall = np.where(
        rho > 1e-9, radial / np.maximum(rho, 1e-9), min(ra, rb)
    )  # the wall's radius that way
    depth = np.minimum(wall - radial, np.minimum(along, volume["length"] - along))
    return np.maximum(depth, 0.0)


def penetration_depths(pose, volumes: dict[str, dict], sides=("L", "R")) -> np.ndarray:
    """How deep (N,) metres, at each frame, the deepest of the character's hand and forearm
    points goes inside any of ``volumes`` (bone name -> :func:`body_volume`, rest frame):
    each palm landmark, each wrist and :data:`FOREARM_SAMPLES` of each forearm's axis. A
    point is carried into each body bone's rest frame by that bone's pose (rotation
    relative to rest about its head), so the volume moves with the bone."""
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
    for bone, volume in volumes.items():
        b = c.bone_names.index(bone)
        rest = quat.rotate_inverse(pose.rotations[:, b, None], limb - heads[:, b, None])
        rest = rest + c.rest_heads[b]
        deepest = np.maximum(deepest, _depth_in_volume(rest, volume).max(axis=1))
    return deepest
