"""Takes as arrays: the bridge's take file turned into what the core and the bake use.

No bpy here. The take format and the wire decoder sit in the layer below both programs
(``common.take``, ``common.wire``); the bridge writes and the add-on reads through the
same modules, so the two can never disagree about a byte.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common import take as take_file
from ..common import wire
from ..common.timecode import Timecode

CAMERA_FIELDS = ("pan", "tilt", "roll", "x", "y", "z", "zoom", "focus")
"""Columns of :attr:`TakeArrays.camera`: degrees (FreeD meaning), metres, raw counts."""

DEFAULT_PERFORMER_NAME = "performer"
"""The name of the one performer of a take recorded before the cast (no ``"cast"``)."""
CAST_FORM = (
    '"cast": a list of {"id": 0..254, "name": "...", "devices": ["..."], '
    '"profile": {...} or null}, one entry per performer'
)
PERFORMERS_FORM = (
    '"performers": an object of device name -> that device\'s performer calibration '
    "(a profile object, or {} or null for none)"
)


class CastError(take_file.TakeError):
    """A take header's ``"cast"`` that cannot be read, or a performer id the take's cast
    does not have; the message names the take, the field and the expected form."""


@dataclass(frozen=True)
class CastMember:
    """One performer of a take: ``id`` (0..254, :attr:`wire.Frame.performer`), ``name``,
    the bridge's ``devices`` that perform it, and ``profile``, the performer calibration
    dict (``PerformerProfile.from_dict`` reads it) or None (a performer on real devices
    whose calibration the take does not carry). ``profile_field`` names the header field
    the profile came from (for error messages), "" when there is none."""

    id: int
    name: str
    devices: tuple[str, ...] = ()
    profile: dict | None = None
    profile_field: str = ""


@dataclass(frozen=True)
class Cast:
    """A take's performers (the header's ``"cast"``), in id order. ``declared`` False: the
    take predates the cast (no ``"cast"``), read as one performer, id 0, whose profile is
    the first calibration in the header's ``"performers"``."""

    members: tuple[CastMember, ...]
    declared: bool = True

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(m.id for m in self.members)

    def get(self, performer: int) -> CastMember | None:
        """The member with id ``performer``, or None."""
        return next((m for m in self.members if m.id == performer), None)

    def member(self, performer: int, path: str | Path = "take") -> CastMember:
        """The member with id ``performer``; :class:`CastError` naming the take and the
        ids it has when there is none."""
        found = self.get(performer)
        if found is None:
            raise CastError(
                f"{path}: performer {performer!r} is not in the take's cast; it has "
                f"{self.describe()}"
            )
        return found

    def describe(self) -> str:
        """``"performers 0 ('anna'), 1 ('ben')"``."""
        listed = ", ".join(f"{m.id} ({m.name!r})" for m in self.members)
        return f"performer{'s' if len(self.members) != 1 else ''} {listed}"

    @classmethod
    def from_header(cls, header: dict, path: str | Path = "take") -> Cast:
        """The cast of a take header (see :data:`CAST_FORM`), or the one-performer fallback
        for a take without one. Raises :class:`CastError` naming the take and the field."""
        performers = _performers(header, path)
        if "cast" not in header:
            found = next(((d, c) for d, c in performers.items() if c), None)
            member = CastMember(0, DEFAULT_PERFORMER_NAME, tuple(performers))
            if found is not None:
                member = CastMember(
                    0,
                    DEFAULT_PERFORMER_NAME,
                    tuple(performers),
                    found[1],
                    f"header performer {found[0]!r}",
                )
            return cls((member,), declared=False)
        cast = header["cast"]
        if not isinstance(cast, list) or not cast:
            raise CastError(f"{path}: header 'cast' is {cast!r}; expected {CAST_FORM}")
        members = [_cast_member(entry, k, performers, path) for k, entry in enumerate(cast)]
        ids = [m.id for m in members]
        twice = sorted({i for i in ids if ids.count(i) > 1})
        if twice:
            raise CastError(
                f"{path}: header 'cast' gives performer id(s) {twice} more than once; "
                "expected one entry per performer"
            )
        return cls(tuple(sorted(members, key=lambda m: m.id)))


def _performers(header: dict, path) -> dict:
    """The header's ``"performers"`` (absent or null: none); :class:`CastError` naming
    the take, the field and :data:`PERFORMERS_FORM` for anything but an object of
    objects (or nulls)."""
    performers = header.get("performers")
    if performers is None:
        return {}
    if not isinstance(performers, dict):
        raise CastError(
            f"{path}: header 'performers' is {_shown(performers)}; expected {PERFORMERS_FORM}"
        )
    for device, calibration in performers.items():
        if calibration is not None and not isinstance(calibration, dict):
            raise CastError(
                f"{path}: header 'performers' {device!r} is {_shown(calibration)}; "
                f"expected {PERFORMERS_FORM}"
            )
    return performers


def _shown(value) -> str:
    """``value`` as an error message shows it: its repr, cut at 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _cast_member(entry, k: int, performers: dict, path) -> CastMember:
    """Entry ``k`` of a header's ``"cast"`` (see :data:`CAST_FORM`). A null profile is
    looked for in ``"performers"`` under the member's devices (the first calibration)."""
    where = f"{path}: header 'cast'[{k}]"
    if not isinstance(entry, dict):
        raise CastError(f"{where} is {entry!r}; expected an object: {CAST_FORM}")
    performer = entry.get("id")
    if (
        not isinstance(performer, int)
        or isinstance(performer, bool)
        or not 0 <= performer <= wire.PERFORMER_MAX
    ):
        raise CastError(f"{where} 'id' is {performer!r}; expected an int 0..{wire.PERFORMER_MAX}")
    name = entry.get("name")
    if not isinstance(name, str) or not name.strip():
        raise CastError(f"{where} 'name' is {name!r}; expected the performer's name (text)")
    devices = entry.get("devices", [])
    if not isinstance(devices, list) or not all(isinstance(d, str) for d in devices):
        raise CastError(f"{where} 'devices' is {devices!r}; expected a list of device names")
    profile = entry.get("profile")
    if profile is not None and not isinstance(profile, dict):
        raise CastError(
            f"{where} 'profile' is {type(profile).__name__}; expected a performer "
            "calibration object or null"
        )
    source = f"header 'cast'[{k}] 'profile'" if profile else ""
    if not profile:
        found = next(((d, performers[d]) for d in devices if performers.get(d)), None)
        if found is not None:
            profile, source = found[1], f"header performer {found[0]!r}"
    return CastMember(performer, name, tuple(devices), profile or None, source)


@dataclass
class TakeArrays:
    """Every complete frame of a take, as arrays in capture-time order.

    ``times_s`` (F,) seconds from the first frame (bridge monotonic capture time);
    ``positions`` (F, 7, 3) metres and ``orientations`` (F, 7, 4) (w, x, y, z) in the
    studio frame, Blender axes, indexed by :data:`bridge.BODY_POINTS`; ``valid``
    (F, 7); ``strain`` (F, C) raw [0, 1] (C = 0 when the take has none); ``camera``
    (F, 8) per :data:`CAMERA_FIELDS` or None; ``camera_valid`` (F,) bool or None.

    The wire v2 columns (so that a bake can key at timecode frames): ``studio_time_ns``
    (F,) int64 capture instants on the studio clock, ns since the Unix epoch,
    :data:`wire.STUDIO_TIME_NONE` where a frame has none; ``timecode_frame`` (F,) int64
    the studio timecode as frames since midnight and ``timecode_rate`` (F,) uint8 its
    rate code (:data:`wire.RATE_CODES`; 0 and frame 0 where a frame has no timecode);
    ``performer`` (F,) uint8 performer ids. A take recorded before v2 (v1 frames) has
    none of the first three and performer 0 throughout.

    ``cast`` the take's performers (:meth:`Cast.from_header`); ``performer_id`` the one
    performer whose frames these are (``load_take(..., performer=ID)``), or None: every
    frame whatever its performer. ``unknown_performers``: performer id -> frames of ids
    the cast does not have (skipped when one performer was selected).
    """

    path: Path
    header: dict
    times_s: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    strain: np.ndarray
    camera: np.ndarray | None
    camera_valid: np.ndarray | None
    studio_time_ns: np.ndarray
    timecode_frame: np.ndarray
    timecode_rate: np.ndarray
    performer: np.ndarray
    report: take_file.TakeReport
    start_ns: int = 0  # the first frame's capture time (bridge monotonic ns): times_s's origin
    cast: Cast = field(
        default_factory=lambda: Cast((CastMember(0, DEFAULT_PERFORMER_NAME),), False)
    )
    performer_id: int | None = None
    unknown_performers: dict[int, int] = field(default_factory=dict)

    @property
    def member(self) -> CastMember:
        """The cast member these frames are of (performer 0 when every frame was read)."""
        return self.cast.member(0 if self.performer_id is None else self.performer_id, self.path)

    def timecode(self, k: int) -> Timecode | None:
        """Frame ``k``'s studio timecode, or None."""
        rate = wire.RATE_BY_CODE.get(int(self.timecode_rate[k]))
        return None if rate is None else Timecode(int(self.timecode_frame[k]), rate)

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0]) if len(self.times_s) else 0.0

    def describe(self) -> str:
        r = self.report
        damage = []
        if r.truncated_bytes:
            damage.append(f"{r.truncated_bytes} bytes of a torn last record")
        if r.corrupt_records:
            damage.append(f"{r.corrupt_records} corrupt records skipped")
        if r.bad_frames:
            damage.append(f"{r.bad_frames} undecodable frames")
        if r.header_damage:
            damage.append(r.header_damage)
        if self.unknown_performers:
            count = sum(self.unknown_performers.values())
            skipped = "" if self.performer_id is None else " skipped"
            ids = "{" + ", ".join(str(i) for i in sorted(self.unknown_performers)) + "}"
            damage.append(f"{count} frames of unknown performer ids {ids}{skipped}")
        tail = f" ({'; '.join(damage)})" if damage else ""
        who = ""
        if self.performer_id is not None and len(self.cast.members) > 1:
            who = f" of performer {self.member.id} ({self.member.name!r})"
        return f"{self.path.name}: {len(self.times_s)} frames{who}, {self.duration_s:.2f} s{tail}"


def read_cast(path: str | Path) -> Cast:
    """The cast of the take at ``path`` (its header's, or the one-performer fallback),
    without decoding its frames: to check the performers asked for before a long bake."""
    return Cast.from_header(take_file.load(path, decode_frames=False).header, path)


def load_take(path: str | Path, performer: int | None = None) -> TakeArrays:
    """Read a take (a crash-cut one too: every complete frame) into arrays.

    ``performer``: only that performer's frames (an id of the take's cast, see
    :class:`Cast`); frames of ids the cast does not have are counted in
    ``unknown_performers`` and never kept. None: every frame, whatever its performer.
    Raises ``common.take.TakeError`` naming the file when it is not a usable take,
    :class:`CastError` (one) for a malformed cast or a performer the cast does not have.
    """
    path = Path(path)
    take = take_file.load(path, decode_frames=False)
    cast = Cast.from_header(take.header, path)
    if performer is not None:
        cast.member(performer, path)
    batch = wire.decode_batch(take.datagrams)
    take.report.bad_frames += len(batch.rejected)
    unknown = ~np.isin(batch.performer, cast.ids)
    counted = np.unique(batch.performer[unknown], return_counts=True)
    unknown_performers = {int(i): int(n) for i, n in zip(*counted, strict=True)}
    keep = None  # every frame (a take of one performer: no copy of any column)
    if performer is not None and not (batch.performer == performer).all():
        keep = np.flatnonzero(batch.performer == performer)
    kept = len(batch) if keep is None else len(keep)
    take.report.frames = kept
    if kept < 2:
        of = "" if performer is None else f" of performer {performer}"
        raise take_file.TakeError(f"{path}: {kept} complete frame(s){of}; a bake needs 2")
    times = batch.capture_time_ns if keep is None else batch.capture_time_ns[keep]
    if keep is None and (np.diff(times) >= 0).all():  # in capture order (the usual take)

        def ordered(array):  # a stable sort would not move anything: no copy
            return array

    else:
        order = np.argsort(times, kind="stable")
        if keep is not None:
            order = keep[order]

        def ordered(array):
            return array[order]

    times = ordered(batch.capture_time_ns)
    strain = ordered(batch.strain).astype(float)
    strain[ordered(batch.strain_status) == wire.STATUS_ABSENT] = 0.0
    camera = camera_valid = None
    if batch.camera_status is not None:
        camera = ordered(
            np.concatenate([batch.camera_angles, batch.camera_position, batch.camera_lens], axis=1)
        ).astype(float)
        camera_valid = ordered(batch.camera_status) <= wire.STATUS_WARNING
    return TakeArrays(
        path=path,
        header=take.header,
        times_s=(times - times[0]) / 1e9,
        positions=ordered(batch.positions),
        orientations=ordered(batch.orientations),
        valid=ordered(batch.valid),
        strain=strain,
        camera=camera,
        camera_valid=camera_valid,
        studio_time_ns=ordered(batch.studio_time_ns),
        timecode_frame=ordered(batch.timecode_frame),
        timecode_rate=ordered(batch.timecode_rate),
        performer=ordered(batch.performer),
        report=take.report,
        start_ns=int(times[0]),
        cast=cast,
        performer_id=performer,
        unknown_performers=unknown_performers,
    )
