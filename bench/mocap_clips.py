"""The committed real captures (``bench/data/mocap/``) and what each shows, for the benches.

``bench/data/mocap/clips.json`` is the manifest: per clip its file (relative to
``bench/data/mocap/``), CMU subject and trial, the BVH conversion, its sha256, which set
it is in (``tune``: constants may be chosen on it; ``score``: only scored) and what it
shows. ``bench/data/mocap/SOURCES.md`` says where every file comes from and why the split
is what it is. :func:`load_manifest` reads and checks it; the measures below are the
ones the manifest's numbers were taken with, from the performer's own joints as the
``bvh://`` performer plays the file (metres, seconds, Blender axes, Z up).

Rows: a range ``[first, last]`` counts the committed file's ``MOTION`` rows from 0, both
ends included. Row 0 of a Daz or MotionBuilder ("mb2") conversion is its rest or T-pose,
which the performer drops (``drop_first=auto``): there performer frame = row - 1, at
(row - 1) / rate seconds of the performance (:func:`frames_of`). Rates are the file's
``Frame Time`` (60 Hz for the committed cuts, resampled from CMU's 120 Hz).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from lucy_live.bridge.performers import open_performer
from lucy_live.bridge.performers.bvh import BvhPerformer

DATA: Final = Path(__file__).resolve().parent / "data" / "mocap"
MANIFEST: Final = DATA / "clips.json"
FORMAT: Final = "lucy-mocap-clips/1"
SETS: Final = ("tune", "score")
CONVERSIONS: Final = ("daz", "max", "mb2")

WALK_KINDS: Final = ("walk_slow", "walk_normal", "walk_brisk", "jog")
# Speed classes (m/s of the root's horizontal travel): slow about 0.5, normal about 1.0,
# brisk about 1.5 (issue 23's three walking speeds), a jog faster than any walk.
SPEED_CLASSES: Final = {
    "walk_slow": (0.0, 0.75),
    "walk_normal": (0.75, 1.35),
    "walk_brisk": (1.35, 2.1),
    "jog": (2.1, 5.0),
}
CONTACT_KINDS: Final = (
    "clap",
    "hand_on_hip",
    "hands_on_head",
    "arms_crossed",
    "hand_to_chin",
    "sitting",
)
OTHER_KINDS: Final = ("jump",)
KINDS: Final = (*WALK_KINDS, *CONTACT_KINDS, *OTHER_KINDS)
# What issue 23 asks the scored set to hold.
REQUIRED_IN_SCORE: Final = (
    "walk_slow",
    "walk_normal",
    "walk_brisk",
    "jog",
    "hands_on_head",
    "arms_crossed",
    "hand_to_chin",
    "sitting",
)
# Held out for independent checks: never fetched, opened or evaluated here.
HELD_OUT: Final = ("14_19", "14_30", "14_04", "131_02", "131_03", "05_01")
# A contact from the performer's own joints: the joint distance under this fraction of
# its stature (the fractions bench/retarget_quality.py uses for the shared clips);
# sitting: the waist this fraction of the stature below its standing height.
CONTACT_FRACTION: Final = {
    "clap": 0.045,
    "hand_on_hip": 0.055,
    "hands_on_head": 0.055,
    "arms_crossed": 0.055,
    "hand_to_chin": 0.055,
}
SEATED_DROP_FRACTION: Final = 0.2


class ManifestError(ValueError):
    """A malformed manifest; the message names the file, the clip and the field."""


@dataclass(frozen=True)
class Episode:
    """One contact episode: ``kind``, its ``rows`` ``(first, last)`` in the committed
    file, the performer ``joints`` whose distance makes it (a pair; ``("waist",)`` for
    sitting) and ``measured_m`` (metres): the smallest distance between them there, for
    sitting the largest drop of the waist below its standing height."""

    kind: str
    rows: tuple[int, int]
    joints: tuple[str, ...]
    measured_m: float


@dataclass(frozen=True)
class Clip:
    """One committed clip (see the module docstring); ``speed_m_s`` for walks and jogs:
    the root's horizontal travel over ``steady_rows`` divided by their time."""

    path: str
    subject: int
    trial: int
    conversion: str
    sha256: str
    set: str
    kinds: tuple[str, ...]
    steady_rows: tuple[int, int] | None
    speed_m_s: float | None
    episodes: tuple[Episode, ...]
    source: dict  # repository, commit, path, sha256 of the original, rows kept, step

    @property
    def name(self) -> str:
        """The CMU take, ``SS_TT`` (``131_01``)."""
        return f"{self.subject:02d}_{self.trial:02d}"

    @property
    def file(self) -> Path:
        return DATA / self.path


@dataclass(frozen=True)
class Manifest:
    clips: tuple[Clip, ...]
    not_found: dict[str, str]  # kind -> why no clip of it is committed


def _field(entry: dict, key: str, kind: type | tuple, where: str) -> Any:
    if key not in entry:
        raise ManifestError(f"{where}: missing field {key!r}")
    value = entry[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ManifestError(f"{where}: field {key!r} must be {kind}, got {value!r}")
    return value


def _rows(value: Any, where: str) -> tuple[int, int]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
        or not 0 <= value[0] <= value[1]
    ):
        raise ManifestError(
            f"{where}: rows must be [first, last], 0 <= first <= last, got {value!r}"
        )
    return value[0], value[1]


def _episode(entry: Any, where: str) -> Episode:
    if not isinstance(entry, dict):
        raise ManifestError(f"{where}: an episode must be an object, got {entry!r}")
    kind = _field(entry, "kind", str, where)
    if kind not in CONTACT_KINDS:
        raise ManifestError(f"{where}: kind {kind!r} is not one of {', '.join(CONTACT_KINDS)}")
    joints = tuple(_field(entry, "joints", list, where))
    if len(joints) != (1 if kind == "sitting" else 2) or not all(
        isinstance(j, str) for j in joints
    ):
        raise ManifestError(f"{where}: joints must be two joint names (sitting: ['waist'])")
    rows = _rows(_field(entry, "rows", list, where), f"{where} rows")
    return Episode(kind, rows, joints, float(_field(entry, "measured_m", (int, float), where)))


SOURCE_FIELDS: Final = ("repository", "commit", "path", "sha256", "rows_kept", "step")


def _source(entry: dict, where: str) -> dict:
    source = _field(entry, "source", dict, where)
    missing = [key for key in SOURCE_FIELDS if key not in source]
    if missing:
        raise ManifestError(f"{where}: source lacks {', '.join(missing)} ({SOURCE_FIELDS})")
    return source


def _clip(entry: Any, where: str) -> Clip:
    if not isinstance(entry, dict):
        raise ManifestError(f"{where}: a clip must be an object, got {entry!r}")
    path = _field(entry, "path", str, where)
    where = f"{where} ({path})"
    conversion = _field(entry, "conversion", str, where)
    if conversion not in CONVERSIONS:
        raise ManifestError(f"{where}: conversion must be one of {CONVERSIONS}, got {conversion!r}")
    chosen = _field(entry, "set", str, where)
    if chosen not in SETS:
        raise ManifestError(f"{where}: set must be 'tune' or 'score', got {chosen!r}")
    kinds = tuple(_field(entry, "kinds", list, where))
    unknown = [k for k in kinds if k not in KINDS]
    if not kinds or unknown:
        raise ManifestError(f"{where}: kinds must be some of {', '.join(KINDS)}, got {kinds}")
    walks = [k for k in kinds if k in WALK_KINDS]
    steady = speed = None
    if walks:
        steady = _rows(_field(entry, "steady_rows", list, where), f"{where} steady_rows")
        speed = float(_field(entry, "speed_m_s", (int, float), where))
    episodes = tuple(
        _episode(e, f"{where} episode {i}") for i, e in enumerate(entry.get("episodes", []))
    )
    digest = _field(entry, "sha256", str, where)
    if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
        raise ManifestError(f"{where}: sha256 must be 64 lower-case hex digits")
    return Clip(
        path,
        _field(entry, "subject", int, where),
        _field(entry, "trial", int, where),
        conversion,
        digest,
        chosen,
        kinds,
        steady,
        speed,
        episodes,
        _source(entry, where),
    )


def load_manifest(path: Path = MANIFEST) -> Manifest:
    """The manifest at ``path``; :class:`ManifestError` names the file, clip and field."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise ManifestError(f"{path}: {err}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ManifestError(f'{path}: expected an object with "format": {FORMAT!r}')
    clips = data.get("clips")
    if not isinstance(clips, list) or not clips:
        raise ManifestError(f"{path}: 'clips' must be a non-empty list")
    not_found = data.get("not_found", {})
    if not isinstance(not_found, dict) or any(k not in KINDS for k in not_found):
        raise ManifestError(f"{path}: 'not_found' must map kinds ({', '.join(KINDS)}) to why")
    return Manifest(tuple(_clip(c, f"{path} clip {i}") for i, c in enumerate(clips)), not_found)


def sha256_of(path: Path) -> str:
    """The sha256 of the file at ``path``, 64 hex digits."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def open_clip(clip: Clip) -> BvhPerformer:
    """The clip through the bridge's ``bvh://`` performer, as a take records it."""
    performer = open_performer(f"bvh://{clip.file}?speed=max")
    assert isinstance(performer, BvhPerformer)
    return performer


def frames_of(performer: BvhPerformer, rows: tuple[int, int]) -> np.ndarray:
    """The performer's frame indices of file rows ``rows`` (inclusive), the dropped
    T-pose row accounted for; raises ValueError for rows outside the played frames."""
    dropped = performer.clip.motion.shape[0] - performer.frames
    first, last = rows[0] - dropped, rows[1] - dropped
    if not 0 <= first <= last < performer.frames:
        raise ValueError(
            f"{performer.clip.path}: rows {rows[0]}..{rows[1]} are outside the played rows "
            f"{dropped}..{dropped + performer.frames - 1}"
        )
    return np.arange(first, last + 1)


def walk_speed(performer: BvhPerformer, rows: tuple[int, int]) -> float:
    """The root's horizontal travel over ``rows`` divided by their time, m/s."""
    frames = frames_of(performer, rows)
    root = performer.positions[frames, performer.roles["waist"], :2]
    travel = float(np.linalg.norm(np.diff(root, axis=0), axis=1).sum())
    return travel / ((len(frames) - 1) / performer.rate_hz)


def joint_distance(performer: BvhPerformer, joints: tuple[str, ...], rows: tuple[int, int]):
    """Per frame of ``rows``: the distance between the two joints (metres), or for
    ``("waist",)`` how far the waist is below its standing height (the 95th percentile
    of its height over the whole clip)."""
    frames = frames_of(performer, rows)
    pos, roles = performer.positions, performer.roles
    if joints == ("waist",):
        height = pos[:, roles["waist"], 2]
        return np.percentile(height, 95) - height[frames]
    a, b = (pos[frames, roles[j]] for j in joints)
    return np.linalg.norm(a - b, axis=-1)


def contact_limit(performer: BvhPerformer, kind: str) -> float:
    """The distance (metres) under which ``kind`` is a contact for this performer (for
    sitting: the waist drop over which the performer sits)."""
    fraction = SEATED_DROP_FRACTION if kind == "sitting" else CONTACT_FRACTION[kind]
    return fraction * performer.dims.height
