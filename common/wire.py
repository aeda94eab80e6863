"""Wire format v2: one UDP datagram per frame, bridge -> Blender. Encoder and decoder.

This module is imported both by the bridge and by the Blender add-on, so it depends on
nothing but the standard library, numpy, the body vocabulary (:mod:`lucy_live.common.body`)
and the timecode arithmetic (:mod:`lucy_live.common.timecode`). The byte layout is
documented in ``docs/wire-format.md``; the constants below are the normative copy.

Frames carry, in the studio frame (Blender axes: right-handed, Z up, metres):

- per body point: position (m), orientation quaternion (w, x, y, z) sensor -> studio,
  status (:data:`STATUS_OK` ...), and the sample's age at capture time (microseconds);
- strain-gauge channels in [0, 1] (raw, before the performer's open/closed calibration);
- optionally the studio camera: pan, tilt, roll (degrees, FreeD meaning), position (m),
  raw zoom and focus encoder counts;
- (v2) the capture instant on the studio clock (ns since the Unix epoch, or
  :data:`STUDIO_TIME_NONE`), the studio timecode (a frame count since midnight, a rate
  code from :data:`RATE_CODES`, 0 = none, and a drop-frame flag bit) and a performer id.

Every datagram starts with the magic ``b"LUCY"`` and the version, says its own length,
carries a 32-bit sequence number and the bridge's monotonic capture time, and ends with a
CRC-32 of everything before it. :func:`encode` writes v2; :func:`decode` and
:func:`decode_batch` read v2 and v1 (a v1 frame has no studio time, no timecode and
performer 0). They check all of it and raise (or, in a batch, count) :class:`WireError`
naming the byte offset and field; nothing from the wire is ever evaluated.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from . import plausibility
from . import timecode as timecodes
from .body import BODY_POINTS, POINT_COUNT
from .timecode import Timecode

MAGIC: Final = b"LUCY"
VERSION: Final = 2  # what encode() writes
VERSION_1: Final = 1  # still decoded: takes recorded before v2, bridges not yet upgraded
DEFAULT_PORT: Final = 47474
MAX_DATAGRAM: Final = 1400  # stays below a typical Ethernet MTU: never fragmented

# Point id on the wire = index in lucy_live.common.body.BODY_POINTS (the sensor order).

STATUS_OK: Final = 0
STATUS_WARNING: Final = 1  # the device flagged the reading (weak signal, out of range)
STATUS_STALE: Final = 2  # no fresh sample within the stale timeout: last known value
STATUS_LOST: Final = 3  # device disconnected or never seen: values are meaningless
STATUS_ABSENT: Final = 255  # decoder only: the point is not in this datagram
STATUS_NAMES: Final = {0: "ok", 1: "warning", 2: "stale", 3: "lost", 255: "absent"}

FLAG_CAMERA: Final = 0x01
FLAG_DROP_FRAME: Final = 0x02  # v2: the timecode is drop-frame (agrees with its rate code)

STUDIO_TIME_NONE: Final = -(2**63)  # v2 studio time "none": the i64 nobody's clock reads
PERFORMER_MAX: Final = 254  # performer ids 0..254; 255 is reserved
RATE_NONE: Final = 0  # v2 rate code: the frame has no timecode
RATE_CODES: Final[dict[timecodes.Rate, int]] = {
    # Stable: a code, once given, never changes meaning. New rates take new codes.
    timecodes.Rate.FPS_23_976: 1,
    timecodes.Rate.FPS_24: 2,
    timecodes.Rate.FPS_25: 3,
    timecodes.Rate.FPS_29_97_DF: 4,
    timecodes.Rate.FPS_29_97_NDF: 5,
    timecodes.Rate.FPS_30: 6,
    timecodes.Rate.FPS_50: 7,
    timecodes.Rate.FPS_59_94_DF: 8,
    timecodes.Rate.FPS_59_94_NDF: 9,
    timecodes.Rate.FPS_60: 10,
}
RATE_BY_CODE: Final[dict[int, timecodes.Rate]] = {code: rate for rate, code in RATE_CODES.items()}
assert set(RATE_CODES) == set(timecodes.Rate) and sorted(RATE_BY_CODE) == list(range(1, 11))

# v2: magic ver flags length seq timecode-frame capture sent studio n_pts n_str performer rate
HEADER = struct.Struct("<4sBBHIIqqqBBBB")
HEADER_V1 = struct.Struct("<4sBBHIqqBBH")  # magic ver flags length seq capture sent n_pts n_str -
PREAMBLE_SIZE: Final = 8  # magic, version, flags, length: the same in every version
POINT = struct.Struct("<BBH3f4fI")  # id status reserved  px py pz  qw qx qy qz  age_us
STRAIN_HEADER = struct.Struct("<BBH")  # status reserved reserved
CAMERA = struct.Struct("<BBH3d3fIIHH")  # id status - pan tilt roll x y z zoom focus user -
CRC = struct.Struct("<I")
_HEADERS: Final = {VERSION_1: HEADER_V1, VERSION: HEADER}
_COUNTS_AT: Final = {VERSION_1: 28, VERSION: 40}  # byte offset of N (points); S follows
assert HEADER.size == 44 and HEADER_V1.size == 32


class WireError(ValueError):
    """A datagram that is not a valid frame (v2 or v1), or a frame that cannot be encoded;
    the message names the byte offset (or the Frame field) and what was expected."""


@dataclass
class CameraState:
    """Camera tracking in one frame: degrees (FreeD meaning), metres, raw encoder counts."""

    camera_id: int = 0
    status: int = STATUS_OK
    pan: float = 0.0
    tilt: float = 0.0
    roll: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    zoom: int = 0
    focus: int = 0
    user: int = 0


def _empty_positions() -> np.ndarray:
    return np.zeros((POINT_COUNT, 3))


def _empty_orientations() -> np.ndarray:
    q = np.zeros((POINT_COUNT, 4))
    q[:, 0] = 1.0
    return q


@dataclass
class Frame:
    """One assembled frame. Arrays are indexed by :data:`lucy_live.common.body.BODY_POINTS`.

    ``positions`` (7, 3) metres and ``orientations`` (7, 4) (w, x, y, z), studio frame;
    ``status`` (7,) uint8 (:data:`STATUS_ABSENT` for points not carried); ``age_us`` (7,)
    microseconds between a sample's arrival and ``capture_time_ns``; ``strain`` (S,)
    values in [0, 1]; ``capture_time_ns`` and ``sent_time_ns`` are
    ``time.monotonic_ns()`` of the bridge's machine (ns).

    ``studio_time_ns`` is the capture instant on the studio clock: ``time.time_ns()``
    (ns since the Unix epoch, the realtime clock the OS keeps on PTP/NTP, shared between
    machines), or None. ``timecode`` is the studio frame (SMPTE, a
    :class:`~lucy_live.common.timecode.Timecode` at the studio's timecode rate) the capture
    instant lies in, or None. ``performer`` is the performer id, 0..254 (0: the first or
    only performer). A v1 datagram decodes with None, None, 0.
    """

    sequence: int = 0
    capture_time_ns: int = 0
    sent_time_ns: int = 0
    positions: np.ndarray = field(default_factory=_empty_positions)
    orientations: np.ndarray = field(default_factory=_empty_orientations)
    status: np.ndarray = field(
        default_factory=lambda: np.full(POINT_COUNT, STATUS_ABSENT, dtype=np.uint8)
    )
    age_us: np.ndarray = field(default_factory=lambda: np.zeros(POINT_COUNT, np.uint32))
    strain: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))
    strain_status: int = STATUS_ABSENT
    camera: CameraState | None = None
    studio_time_ns: int | None = None  # capture instant, studio clock: ns since the epoch
    timecode: Timecode | None = None  # the studio frame (SMPTE) the capture instant lies in
    performer: int = 0  # performer id, 0..254 (0: the first or only performer)

    @property
    def valid(self) -> np.ndarray:
        """(7,) bool: points whose values can be used (ok or warning)."""
        return self.status <= STATUS_WARNING


def _check_finite(frame: Frame, carried: list[int], strain: np.ndarray, has_strain: bool):
    """Raise :class:`WireError` naming the field for a NaN or infinity anywhere."""
    for i in carried:
        if not (np.isfinite(frame.positions[i]).all() and np.isfinite(frame.orientations[i]).all()):
            raise WireError(f"point {i} ({BODY_POINTS[i]}) has a non-finite value")
    if has_strain and not np.isfinite(strain).all():
        raise WireError("strain has a non-finite value")
    camera = frame.camera
    if (
        camera is not None
        and not np.isfinite(
            np.asarray((camera.pan, camera.tilt, camera.roll, *camera.position), dtype=float)
        ).all()
    ):
        raise WireError("camera has a non-finite value")


def _v2_fields(frame: Frame) -> tuple[int, int, int, int, int]:
    """``(studio time, timecode frame, rate code, drop flag, performer)`` as written, or a
    :class:`WireError` naming the Frame field that cannot be."""
    studio = frame.studio_time_ns
    if studio is None:
        studio = STUDIO_TIME_NONE
    elif not isinstance(studio, int | np.integer) or isinstance(studio, bool):
        raise WireError(
            f"studio_time_ns is {studio!r}; expected an int (ns since the Unix epoch) or None"
        )
    elif not STUDIO_TIME_NONE < int(studio) < 2**63:
        raise WireError(
            f"studio_time_ns {studio} does not fit the wire's i64 "
            f"(expected {STUDIO_TIME_NONE + 1}..{2**63 - 1}; {STUDIO_TIME_NONE} means none)"
        )
    timecode = frame.timecode
    if timecode is None:
        tc_frame, rate_code, drop = 0, RATE_NONE, 0
    elif isinstance(timecode, Timecode):
        tc_frame, rate_code = timecode.frame, RATE_CODES[timecode.rate]
        drop = FLAG_DROP_FRAME if timecode.rate.drop_frame else 0
    else:
        raise WireError(f"timecode is {timecode!r}; expected a common.timecode.Timecode or None")
    performer = frame.performer
    if (
        not isinstance(performer, int | np.integer)
        or isinstance(performer, bool)
        or not 0 <= int(performer) <= PERFORMER_MAX
    ):
        raise WireError(f"performer is {performer!r}; expected an int 0..{PERFORMER_MAX}")
    return int(studio), tc_frame, rate_code, drop, int(performer)


def encode(frame: Frame) -> bytes:
    """The v2 datagram for ``frame`` (points with status ABSENT are left out; a frame
    without studio time or timecode says so: :data:`STUDIO_TIME_NONE`, rate code 0).

    Raises :class:`WireError` naming the field for a non-finite value anywhere in the
    datagram (no NaN or infinity ever goes on the wire, or into a take), or for a studio
    time, timecode or performer id the wire cannot carry."""
    carried = [i for i in range(POINT_COUNT) if frame.status[i] != STATUS_ABSENT]
    strain = np.asarray(frame.strain, dtype=np.float32)
    has_strain = frame.strain_status != STATUS_ABSENT
    _check_finite(frame, carried, strain, has_strain)
    studio, tc_frame, rate_code, drop, performer = _v2_fields(frame)
    n_strain = len(strain) if has_strain else 0
    if n_strain > 64:
        raise WireError(f"{n_strain} strain channels; at most 64 fit a datagram")
    length = (
        HEADER.size
        + POINT.size * len(carried)
        + ((STRAIN_HEADER.size + 4 * n_strain) if has_strain else 0)
        + (CAMERA.size if frame.camera is not None else 0)
        + CRC.size
    )
    flags = (FLAG_CAMERA if frame.camera is not None else 0) | drop
    parts = [
        HEADER.pack(
            MAGIC,
            VERSION,
            flags,
            length,
            frame.sequence & 0xFFFFFFFF,
            tc_frame,
            frame.capture_time_ns,
            frame.sent_time_ns,
            studio,
            len(carried),
            n_strain if has_strain else 0xFF,
            performer,
            rate_code,
        )
    ]
    positions = frame.positions
    orientations = frame.orientations
    for i in carried:
        p = positions[i]
        q = orientations[i]
        parts.append(
            POINT.pack(
                i,
                int(frame.status[i]),
                0,
                p[0],
                p[1],
                p[2],
                q[0],
                q[1],
                q[2],
                q[3],
                min(int(frame.age_us[i]), 0xFFFFFFFF),
            )
        )
    if has_strain:
        parts.append(STRAIN_HEADER.pack(frame.strain_status, 0, 0))
        parts.append(strain.astype("<f4").tobytes())
    camera = frame.camera
    if camera is not None:
        parts.append(
            CAMERA.pack(
                camera.camera_id & 0xFF,
                camera.status,
                0,
                camera.pan,
                camera.tilt,
                camera.roll,
                *camera.position,
                camera.zoom & 0xFFFFFFFF,
                camera.focus & 0xFFFFFFFF,
                camera.user & 0xFFFF,
                0,
            )
        )
    body = b"".join(parts)
    return body + CRC.pack(zlib.crc32(body))


def _timecode_from_wire(flags: int, rate_code: int, tc_frame: int) -> Timecode | None:
    """The v2 header's timecode (bytes 5 bit 1, 12-15, 43), checked; None for rate code 0."""
    drop = bool(flags & FLAG_DROP_FRAME)
    if rate_code != RATE_NONE and rate_code not in RATE_BY_CODE:
        raise WireError(
            f"byte 43 (timecode rate) is {rate_code}; expected 0 (no timecode) or "
            + ", ".join(f"{code} ({rate})" for code, rate in RATE_BY_CODE.items())
        )
    rate = RATE_BY_CODE.get(rate_code)
    if drop != (rate is not None and rate.drop_frame):
        if rate is None:
            kind = "0 (no timecode)"
        else:
            form = "a drop-frame" if rate.drop_frame else "a non-drop"
            kind = f"{rate_code} ({rate}, {form} rate)"
        raise WireError(
            f"byte 5 (flags) bit 1 (drop-frame) is {'set' if drop else 'clear'} but byte 43 "
            f"(timecode rate) is {kind}"
        )
    if rate is None:
        if tc_frame:
            raise WireError(
                f"bytes 12-15 (timecode frame) are {tc_frame} but byte 43 (timecode rate) is "
                "0 (no timecode); expected 0"
            )
        return None
    if tc_frame >= rate.frames_per_day:
        raise WireError(
            f"bytes 12-15 (timecode frame) are {tc_frame}; a day at {rate} has "
            f"{rate.frames_per_day} frames (expected 0..{rate.frames_per_day - 1})"
        )
    return Timecode(tc_frame, rate)


def _frame_head(data: bytes, version: int, flags: int) -> tuple[Frame, int, int]:
    """The frame with its header fields, and the point and strain counts (checked)."""
    if version == VERSION_1:
        (_, _, _, _, sequence, capture, sent, n_points, n_strain, _) = HEADER_V1.unpack_from(data)
        return Frame(sequence, capture, sent), n_points, n_strain
    (_, _, _, _, sequence, tc_frame, capture, sent, studio, n_points, n_strain, performer, rate) = (
        HEADER.unpack_from(data)
    )
    if performer > PERFORMER_MAX:
        raise WireError(f"byte 42 (performer) is {performer}; expected 0..{PERFORMER_MAX}")
    frame = Frame(sequence, capture, sent)
    frame.studio_time_ns = None if studio == STUDIO_TIME_NONE else studio
    frame.timecode = _timecode_from_wire(flags, rate, tc_frame)
    frame.performer = performer
    return frame, n_points, n_strain


def _check_framing(data: bytes) -> tuple[int, int]:
    """``(version, flags)`` of a datagram whose size, magic, version, length and CRC hold."""
    smallest = HEADER_V1.size + CRC.size
    if len(data) < smallest:
        raise WireError(f"datagram is {len(data)} bytes; a frame has at least {smallest}")
    if len(data) > MAX_DATAGRAM:
        raise WireError(f"datagram is {len(data)} bytes; a frame has at most {MAX_DATAGRAM}")
    magic, version, flags, length = struct.unpack_from("<4sBBH", data)
    if magic != MAGIC:
        raise WireError(f"bytes 0-3 are {magic!r}; expected {MAGIC!r} (not a Lucy frame)")
    if version not in _HEADERS:
        raise WireError(
            f"byte 4 (version) is {version}; this decoder reads versions {VERSION_1} and {VERSION}"
        )
    if len(data) < _HEADERS[version].size + CRC.size:
        raise WireError(
            f"datagram is {len(data)} bytes; a v{version} frame has at least "
            f"{_HEADERS[version].size + CRC.size}"
        )
    if length != len(data):
        raise WireError(f"bytes 6-7 (length) say {length}; the datagram has {len(data)} bytes")
    (crc,) = CRC.unpack_from(data, len(data) - CRC.size)
    if crc != zlib.crc32(data[: -CRC.size]):
        raise WireError(f"CRC-32 at byte {len(data) - CRC.size} does not match the datagram")
    return version, flags


def _check_point(offset: int, point_id: int, position, orientation) -> None:
    """Raise :class:`WireError` naming the bytes of a point (its record at ``offset``)
    whose finite values are still implausible (:mod:`.plausibility`)."""
    name = BODY_POINTS[point_id]
    problem = plausibility.position_problem(position)
    if problem is not None:
        raise WireError(
            f"bytes {offset + 4}-{offset + 15} (point {point_id} ({name}) position) {problem}"
        )
    problem = plausibility.quaternion_problem(orientation)
    if problem is not None:
        raise WireError(
            f"bytes {offset + 16}-{offset + 31} (point {point_id} ({name}) orientation) {problem}"
        )


def _check_strain(offset: int, strain: np.ndarray) -> None:
    """Raise :class:`WireError` naming the bytes of the first strain value (channels from
    ``offset``) outside :data:`.plausibility.STRAIN_RANGE`."""
    for k, value in enumerate(strain.tolist()):
        problem = plausibility.strain_problem(value)
        if problem is not None:
            raise WireError(
                f"bytes {offset + 4 * k}-{offset + 4 * k + 3} (strain channel {k}) {problem}"
            )


def decode(datagram: bytes | bytearray | memoryview) -> Frame:
    """Check and decode one datagram, v2 or v1 (a v1 frame decodes with
    ``studio_time_ns`` None, ``timecode`` None, ``performer`` 0); raises
    :class:`WireError` naming the byte offset and field of what is wrong."""
    data = bytes(datagram)
    version, flags = _check_framing(data)
    header = _HEADERS[version]
    frame, n_points, n_strain = _frame_head(data, version, flags)
    has_strain = n_strain != 0xFF
    expected = (
        header.size
        + POINT.size * n_points
        + ((STRAIN_HEADER.size + 4 * n_strain) if has_strain else 0)
        + (CAMERA.size if flags & FLAG_CAMERA else 0)
        + CRC.size
    )
    if expected != len(data):
        at = _COUNTS_AT[version]
        raise WireError(
            f"bytes {at}-{at + 1} (counts: {n_points} points, {n_strain} strain) imply "
            f"{expected} bytes; the datagram has {len(data)}"
        )
    offset = header.size
    for _ in range(n_points):
        (point_id, status, _, px, py, pz, qw, qx, qy, qz, age) = POINT.unpack_from(data, offset)
        if point_id >= POINT_COUNT:
            raise WireError(f"byte {offset} (point id) is {point_id}; expected 0..6")
        if status > STATUS_LOST:
            raise WireError(f"byte {offset + 1} (status) is {status}; expected 0..3")
        if not all(math.isfinite(v) for v in (px, py, pz, qw, qx, qy, qz)):
            raise WireError(
                f"bytes {offset + 4}-{offset + 31} (point {point_id}) hold a non-finite value"
            )
        _check_point(offset, point_id, (px, py, pz), (qw, qx, qy, qz))
        frame.positions[point_id] = (px, py, pz)
        frame.orientations[point_id] = (qw, qx, qy, qz)
        frame.status[point_id] = status
        frame.age_us[point_id] = age
        offset += POINT.size
    if has_strain:
        (frame.strain_status, _, _) = STRAIN_HEADER.unpack_from(data, offset)
        offset += STRAIN_HEADER.size
        frame.strain = np.frombuffer(data, dtype="<f4", count=n_strain, offset=offset).copy()
        if not np.isfinite(frame.strain).all():
            raise WireError(
                f"bytes {offset}-{offset + 4 * n_strain - 1} (strain) hold a non-finite value"
            )
        _check_strain(offset, frame.strain)
        offset += 4 * n_strain
    if flags & FLAG_CAMERA:
        (cid, status, _, pan, tilt, roll, x, y, z, zoom, focus, user, _) = CAMERA.unpack_from(
            data, offset
        )
        if not all(math.isfinite(v) for v in (pan, tilt, roll, x, y, z)):
            raise WireError(f"bytes {offset + 4}-{offset + 39} (camera) hold a non-finite value")
        problem = plausibility.camera_problem(pan, tilt, roll, (x, y, z))
        if problem is not None:
            raise WireError(f"bytes {offset + 4}-{offset + 39} (camera): {problem}")
        frame.camera = CameraState(cid, status, pan, tilt, roll, (x, y, z), zoom, focus, user)
    return frame


# --------------------------------------------------------------------------------------
# Many datagrams at once (a take being baked): the same checks as decode(), vectorised.

_HEADER_V1_DTYPE = np.dtype(
    [
        ("magic", "S4"),
        ("version", "u1"),
        ("flags", "u1"),
        ("length", "<u2"),
        ("sequence", "<u4"),
        ("capture", "<i8"),
        ("sent", "<i8"),
        ("n_points", "u1"),
        ("n_strain", "u1"),
        ("reserved", "<u2"),
    ]
)
_HEADER_DTYPE = np.dtype(
    [
        ("magic", "S4"),
        ("version", "u1"),
        ("flags", "u1"),
        ("length", "<u2"),
        ("sequence", "<u4"),
        ("timecode", "<u4"),
        ("capture", "<i8"),
        ("sent", "<i8"),
        ("studio", "<i8"),
        ("n_points", "u1"),
        ("n_strain", "u1"),
        ("performer", "u1"),
        ("rate", "u1"),
    ]
)
_POINT_DTYPE = np.dtype(
    [
        ("id", "u1"),
        ("status", "u1"),
        ("reserved", "<u2"),
        ("position", "<f4", (3,)),
        ("orientation", "<f4", (4,)),
        ("age", "<u4"),
    ]
)
_CAMERA_DTYPE = np.dtype(
    [
        ("id", "u1"),
        ("status", "u1"),
        ("reserved", "<u2"),
        ("angles", "<f8", (3,)),
        ("position", "<f4", (3,)),
        ("zoom", "<u4"),
        ("focus", "<u4"),
        ("user", "<u2"),
        ("reserved2", "<u2"),
    ]
)
assert _HEADER_DTYPE.itemsize == HEADER.size and _POINT_DTYPE.itemsize == POINT.size
assert _HEADER_V1_DTYPE.itemsize == HEADER_V1.size
_HEADER_DTYPES: Final = {VERSION_1: _HEADER_V1_DTYPE, VERSION: _HEADER_DTYPE}
# By rate code (0 = none): the frames in a day (a count must be below it; with no
# timecode only 0 is) and whether the drop-frame flag must be set.
_DAY_FRAMES = np.array([1] + [RATE_BY_CODE[c].frames_per_day for c in range(1, 11)], np.int64)
_DROP_BY_CODE = np.array([False] + [RATE_BY_CODE[c].drop_frame for c in range(1, 11)])
assert _CAMERA_DTYPE.itemsize == CAMERA.size


@dataclass
class FrameBatch:
    """Frames decoded together, as arrays over F frames (same meaning as :class:`Frame`).

    ``positions`` (F, 7, 3) metres, ``orientations`` (F, 7, 4) (w, x, y, z), ``status``
    (F, 7) (:data:`STATUS_ABSENT` where a point is not carried), ``age_us`` (F, 7),
    ``strain`` (F, S) with S the most channels any frame has (zero-filled), ``strain_status``
    (F,); ``camera_*`` arrays are None when no frame carries the camera, else
    ``camera_status`` is :data:`STATUS_ABSENT` for frames without it.

    The v2 columns, for v1 rows too: ``studio_time_ns`` (F,) int64 ns since the Unix
    epoch, :data:`STUDIO_TIME_NONE` where a frame has none (every v1 row);
    ``timecode_frame`` (F,) int64 frames since midnight and ``timecode_rate`` (F,) uint8
    the rate code (:data:`RATE_CODES`; 0 and frame 0 where a frame has no timecode);
    ``performer`` (F,) uint8 (0 for v1). ``rejected`` lists the input indices that failed
    a check (skipped, like a bad datagram on the wire).
    """

    sequence: np.ndarray
    capture_time_ns: np.ndarray
    sent_time_ns: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    status: np.ndarray
    age_us: np.ndarray
    strain: np.ndarray
    strain_status: np.ndarray
    camera_status: np.ndarray | None
    camera_angles: np.ndarray | None  # (F, 3) pan, tilt, roll degrees
    camera_position: np.ndarray | None  # (F, 3) metres
    camera_lens: np.ndarray | None  # (F, 2) zoom, focus raw counts
    studio_time_ns: np.ndarray
    timecode_frame: np.ndarray
    timecode_rate: np.ndarray
    performer: np.ndarray
    rejected: list[int]

    def __len__(self) -> int:
        return len(self.sequence)

    @property
    def valid(self) -> np.ndarray:
        """(F, 7) bool: points whose values can be used (ok or warning)."""
        return self.status <= STATUS_WARNING

    def timecode(self, k: int) -> Timecode | None:
        """Frame ``k``'s timecode (as :attr:`Frame.timecode`), or None."""
        rate = RATE_BY_CODE.get(int(self.timecode_rate[k]))
        return None if rate is None else Timecode(int(self.timecode_frame[k]), rate)

    def studio_time(self, k: int) -> int | None:
        """Frame ``k``'s studio time in ns since the Unix epoch (as
        :attr:`Frame.studio_time_ns`), or None."""
        value = int(self.studio_time_ns[k])
        return None if value == STUDIO_TIME_NONE else value


Layout = tuple[int, int, int, int]
"""A datagram layout: (version, point count, strain width or 255, camera flag)."""


def _layout_dtype(layout: Layout) -> np.dtype:
    version, n_points, n_strain, flags = layout
    fields = [("header", _HEADER_DTYPES[version]), ("points", _POINT_DTYPE, (n_points,))]
    if n_strain != 0xFF:
        fields += [("strain_head", "<u4"), ("strain", "<f4", (n_strain,))]
    if flags & FLAG_CAMERA:
        fields.append(("camera", _CAMERA_DTYPE))
    fields.append(("crc", "<u4"))
    return np.dtype(fields)


_EVERY_POINT = np.arange(POINT_COUNT)
_CRC_RESIDUE = 0x2144DF1C
"""``zlib.crc32`` of any message followed by its own CRC-32, little-endian."""


class _Datagrams:
    """The datagrams of one batch, read as numpy rows. Datagrams all of one length (a
    take's frames, as the bridge sends them) are rows of one array, read without copies;
    others are joined for just the rows asked for."""

    def __init__(self, datagrams) -> None:
        self.datagrams = [bytes(d) for d in datagrams]
        self.count = len(self.datagrams)
        self.lengths = np.fromiter(map(len, self.datagrams), dtype=np.int64, count=self.count)
        lengths = self.lengths
        same_length = self.count > 0 and lengths[0] > 0 and bool((lengths == lengths[0]).all())
        self.joined = b"".join(self.datagrams) if same_length else b""
        self.table = (
            np.frombuffer(self.joined, np.uint8).reshape(self.count, -1) if same_length else None
        )

    def heads(self, rows: np.ndarray, size: int) -> np.ndarray:
        """The first ``size`` bytes of ``rows`` (each at least that long), (len(rows),
        size) uint8."""
        if self.table is not None:
            return self.table[rows, :size]
        head = b"".join(self.datagrams[i][:size] for i in rows)
        return np.frombuffer(head, np.uint8).reshape(-1, size)

    def records(self, rows: np.ndarray, dtype: np.dtype) -> np.ndarray:
        """``rows`` (all of one layout) as structured records of ``dtype``."""
        table = self.table
        if table is not None and len(rows) == self.count:  # all of them: as read
            return np.frombuffer(self.joined, dtype=dtype)
        if table is not None:
            return table[rows].view(dtype)[:, 0]
        return np.frombuffer(b"".join(self.datagrams[i] for i in rows), dtype=dtype)


def _framing_ok(source: _Datagrams) -> np.ndarray:
    """Stage 1: (F,) bool, the datagrams of a possible length whose CRC-32 holds."""
    lengths = source.lengths
    ok = (lengths >= HEADER_V1.size + CRC.size) & (lengths <= MAX_DATAGRAM)
    # A datagram's CRC-32 run on through its own (little-endian) CRC always leaves the
    # same residue, and only the right CRC does (4 appended bytes map one-to-one onto the
    # result): the check without a copy of each datagram less its tail.
    ok &= np.fromiter(
        (zlib.crc32(d) == _CRC_RESIDUE for d in source.datagrams), dtype=bool, count=source.count
    )
    return ok


def _layouts_of(source: _Datagrams, ok: np.ndarray) -> dict[Layout, np.ndarray]:
    """Stage 2: the header checks, and the rows of each layout (version, point count,
    strain width, camera flag), on the headers of all datagrams at once. Clears ``ok``
    where a header does not check."""
    layouts: dict[Layout, np.ndarray] = {}
    checked = np.nonzero(ok)[0]
    if not len(checked):
        return layouts
    heads = source.heads(checked, PREAMBLE_SIZE)
    fits = (heads[:, :4] == np.frombuffer(MAGIC, np.uint8)).all(axis=1)
    fits &= heads[:, 6] + (heads[:, 7].astype(np.int64) << 8) == source.lengths[checked]
    versions = heads[:, 4]
    for version, header in _HEADERS.items():
        of_version = fits & (versions == version)
        of_version &= source.lengths[checked] >= header.size + CRC.size
        rows = checked[of_version]
        fits &= ~(versions == version) | of_version
        if not len(rows):
            continue
        at = _COUNTS_AT[version]
        # (point count, strain width, camera flag) as one number per datagram
        flag_byte, n_points, n_strain = source.heads(rows, header.size)[:, [5, at, at + 1]].T
        codes = (n_points.astype(np.int64) << 9) | (n_strain.astype(np.int64) << 1)
        codes |= (flag_byte & FLAG_CAMERA) != 0
        for code in np.unique(codes).tolist():
            flags = FLAG_CAMERA if code & 1 else 0
            layouts[version, code >> 9, (code >> 1) & 0xFF, flags] = rows[codes == code]
    fits &= np.isin(versions, list(_HEADERS))
    ok[checked[~fits]] = False
    return layouts


class _BatchArrays:
    """Stage 3: the output arrays over every input datagram, as a frame without data
    would leave them (points absent at the origin, identity orientations, no studio time,
    no timecode, performer 0)."""

    def __init__(self, count: int, layouts: dict[Layout, np.ndarray]) -> None:
        self.sequence = np.zeros(count, np.int64)
        self.capture = np.zeros(count, np.int64)
        self.sent = np.zeros(count, np.int64)
        self.studio = np.full(count, STUDIO_TIME_NONE, np.int64)
        self.timecode_frame = np.zeros(count, np.int64)
        self.timecode_rate = np.zeros(count, np.uint8)
        self.performer = np.zeros(count, np.uint8)
        self.positions = np.zeros((count, POINT_COUNT, 3))
        self.orientations = np.zeros((count, POINT_COUNT, 4))
        self.orientations[..., 0] = 1.0
        self.status = np.full((count, POINT_COUNT), STATUS_ABSENT, np.uint8)
        self.age = np.zeros((count, POINT_COUNT), np.uint32)
        widths = [n_str for (_, _, n_str, _) in layouts if n_str != 0xFF]
        self.strain = np.zeros((count, max(widths, default=0)), np.float32)
        self.strain_status = np.full(count, STATUS_ABSENT, np.uint8)
        has_camera = any(flags for (_, _, _, flags) in layouts)
        self.camera_status = np.full(count, STATUS_ABSENT, np.uint8) if has_camera else None
        self.camera_angles = np.zeros((count, 3)) if has_camera else None
        self.camera_position = np.zeros((count, 3)) if has_camera else None
        self.camera_lens = np.zeros((count, 2), np.int64) if has_camera else None

    def fill(self, rows: np.ndarray, records: np.ndarray, layout: Layout) -> None:
        """Copy checked ``records`` (of one ``layout``) into their ``rows`` (ascending)."""
        version, _, n_strain, flags = layout
        # Every row (a take of one layout, nothing rejected): slices, not scatters.
        at = slice(None) if len(rows) == len(self.sequence) else rows
        header = records["header"]
        self.sequence[at] = header["sequence"]
        self.capture[at] = header["capture"]
        self.sent[at] = header["sent"]
        if version == VERSION:
            self.studio[at] = header["studio"]
            self.timecode_frame[at] = header["timecode"]
            self.timecode_rate[at] = header["rate"]
            self.performer[at] = header["performer"]
        points = records["points"]
        ids = points["id"].astype(np.intp)
        if points.shape[1] == POINT_COUNT and (ids == _EVERY_POINT).all():
            # Every point, in body order (what the bridge sends): rows, not a scatter.
            target, ids = at, slice(None)
        else:
            target = rows[:, None]
        self.positions[target, ids] = points["position"]
        self.orientations[target, ids] = points["orientation"]
        self.status[target, ids] = points["status"]
        self.age[target, ids] = points["age"]
        if n_strain != 0xFF:
            self.strain_status[at] = records["strain_head"] & 0xFF
            self.strain[at, :n_strain] = records["strain"]
        if flags & FLAG_CAMERA:
            camera = records["camera"]
            self.camera_status[at] = camera["status"]
            self.camera_angles[at] = camera["angles"]
            self.camera_position[at] = camera["position"]
            self.camera_lens[at, 0] = camera["zoom"]
            self.camera_lens[at, 1] = camera["focus"]


def _bad_v2_header(header: np.ndarray) -> np.ndarray:
    """(R,) bool: v2 headers with an unknown rate code, a drop-frame flag that disagrees
    with it, a timecode frame past the day at that rate (or not 0 without a rate), or
    performer 255."""
    rate = header["rate"]
    known = rate < len(_DAY_FRAMES)
    code = np.where(known, rate, RATE_NONE)
    bad = ~known | (header["timecode"] >= _DAY_FRAMES[code])
    bad |= ((header["flags"] & FLAG_DROP_FRAME) != 0) != _DROP_BY_CODE[code]
    bad |= header["performer"] > PERFORMER_MAX
    return bad


def _implausible(records: np.ndarray, layout: Layout) -> np.ndarray:
    """Stage 4: (R,) bool, records with an unknown point or status, a non-finite value,
    a finite value outside the shared limits (:mod:`.plausibility`: the studio volume,
    unit quaternions, strain in 0..1, the camera's ranges), or (v2) a timecode or
    performer :func:`decode` refuses. (NaN compares false, so "not within" catches it.)"""
    version, _, n_strain, flags = layout
    points = records["points"]
    bad = ((points["id"] >= POINT_COUNT) | (points["status"] > STATUS_LOST)).any(axis=1)
    positions = points["position"].astype(np.float64)
    orientations = points["orientation"].astype(np.float64)
    volume = plausibility.STUDIO_VOLUME_M
    bad |= ~(np.einsum("rpi,rpi->rp", positions, positions) <= volume * volume).all(axis=1)
    unit = np.abs(np.einsum("rpi,rpi->rp", orientations, orientations) - 1.0)
    bad |= ~(unit <= plausibility.UNIT_TOLERANCE).all(axis=1)
    if version == VERSION:
        bad |= _bad_v2_header(records["header"])
    if n_strain != 0xFF:
        low, high = plausibility.STRAIN_RANGE
        strain = records["strain"]
        bad |= ~((strain >= low) & (strain <= high)).all(axis=1)
    if flags & FLAG_CAMERA:
        angles = records["camera"]["angles"]
        limits = np.array(
            [
                plausibility.CAMERA_MAX_ANGLE_DEG,
                plausibility.CAMERA_MAX_TILT_DEG,
                plausibility.CAMERA_MAX_ANGLE_DEG,
            ]
        )
        bad |= ~(np.abs(angles) <= limits).all(axis=1)
        where = records["camera"]["position"].astype(np.float64)
        reach = plausibility.CAMERA_RANGE_M
        bad |= ~(np.einsum("ri,ri->r", where, where) <= reach * reach)
    return bad


def decode_batch(datagrams) -> FrameBatch:
    """Check and decode many datagrams (e.g. every frame of a take) in a few numpy passes;
    v2 and v1 may be mixed, each read by its own layout.

    Every check of :func:`decode` applies; a datagram that fails one is left out and its
    index listed in :attr:`FrameBatch.rejected` instead of raising.
    """
    source = _Datagrams(datagrams)
    ok = _framing_ok(source)
    layouts = _layouts_of(source, ok)
    arrays = _BatchArrays(source.count, layouts)
    for layout, rows in layouts.items():
        dtype = _layout_dtype(layout)
        fits = source.lengths[rows] == dtype.itemsize
        ok[rows[~fits]] = False
        rows = rows[fits]
        if not len(rows):
            continue
        records = source.records(rows, dtype)
        bad = _implausible(records, layout)
        if bad.any():
            ok[rows[bad]] = False
            rows, records = rows[~bad], records[~bad]
        arrays.fill(rows, records, layout)
    return _picked(arrays, ok)


def _picked(arrays: _BatchArrays, ok: np.ndarray) -> FrameBatch:
    """Stage 5: the batch of the datagrams that passed every check."""
    every = np.arange(len(ok))
    keep = None if ok.all() else every[ok]

    def pick(array):
        # Nothing rejected (the usual take): the arrays as they are. An hour's take is
        # hundreds of megabytes of them, and a copy is not free.
        return array if array is None or keep is None else array[keep]

    return FrameBatch(
        sequence=pick(arrays.sequence),
        capture_time_ns=pick(arrays.capture),
        sent_time_ns=pick(arrays.sent),
        positions=pick(arrays.positions),
        orientations=pick(arrays.orientations),
        status=pick(arrays.status),
        age_us=pick(arrays.age),
        strain=pick(arrays.strain),
        strain_status=pick(arrays.strain_status),
        camera_status=pick(arrays.camera_status),
        camera_angles=pick(arrays.camera_angles),
        camera_position=pick(arrays.camera_position),
        camera_lens=pick(arrays.camera_lens),
        studio_time_ns=pick(arrays.studio),
        timecode_frame=pick(arrays.timecode_frame),
        timecode_rate=pick(arrays.timecode_rate),
        performer=pick(arrays.performer),
        rejected=[int(i) for i in every[~ok]],
    )
