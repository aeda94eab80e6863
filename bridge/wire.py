"""Wire format v1: one UDP datagram per frame, bridge -> Blender. Encoder and decoder.

This module is imported both by the bridge and by the Blender add-on, so it depends on
nothing but the standard library and numpy (no sibling imports). The byte layout is
documented in ``docs/wire-format.md``; the constants below are the normative copy.

Frames carry, in the studio frame (Blender axes: right-handed, Z up, metres):

- per body point: position (m), orientation quaternion (w, x, y, z) sensor -> studio,
  status (:data:`STATUS_OK` ...), and the sample's age at capture time (microseconds);
- strain-gauge channels in [0, 1] (raw, before the performer's open/closed calibration);
- optionally the studio camera: pan, tilt, roll (degrees, FreeD meaning), position (m),
  raw zoom and focus encoder counts.

Every datagram starts with the magic ``b"LUCY"`` and the version, says its own length,
carries a 32-bit sequence number and the bridge's monotonic capture time, and ends with a
CRC-32 of everything before it. :func:`decode` checks all of that and raises
:class:`WireError` naming the byte offset; it never evaluates anything from the wire.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Final

import numpy as np

MAGIC: Final = b"LUCY"
VERSION: Final = 1
DEFAULT_PORT: Final = 47474
MAX_DATAGRAM: Final = 1400  # stays below a typical Ethernet MTU: never fragmented

POINT_NAMES: Final = ("waist", "neck", "head", "hand.L", "hand.R", "foot.L", "foot.R")
"""Point id on the wire = index in this tuple (the performers' BODY_POINTS order)."""

STATUS_OK: Final = 0
STATUS_WARNING: Final = 1  # the device flagged the reading (weak signal, out of range)
STATUS_STALE: Final = 2  # no fresh sample within the stale timeout: last known value
STATUS_LOST: Final = 3  # device disconnected or never seen: values are meaningless
STATUS_ABSENT: Final = 255  # decoder only: the point is not in this datagram
STATUS_NAMES: Final = {0: "ok", 1: "warning", 2: "stale", 3: "lost", 255: "absent"}

FLAG_CAMERA: Final = 0x01

HEADER = struct.Struct("<4sBBHIqqBBH")  # magic ver flags length seq capture sent n_pts n_str -
POINT = struct.Struct("<BBH3f4fI")  # id status reserved  px py pz  qw qx qy qz  age_us
STRAIN_HEADER = struct.Struct("<BBH")  # status reserved reserved
CAMERA = struct.Struct("<BBH3d3fIIHH")  # id status - pan tilt roll x y z zoom focus user -
CRC = struct.Struct("<I")


class WireError(ValueError):
    """A datagram that is not a valid v1 frame; the message names the offset and field."""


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
    return np.zeros((len(POINT_NAMES), 3))


def _empty_orientations() -> np.ndarray:
    q = np.zeros((len(POINT_NAMES), 4))
    q[:, 0] = 1.0
    return q


@dataclass
class Frame:
    """One assembled frame. Arrays are indexed by :data:`POINT_NAMES`.

    ``positions`` (7, 3) metres and ``orientations`` (7, 4) (w, x, y, z), studio frame;
    ``status`` (7,) uint8 (:data:`STATUS_ABSENT` for points not carried); ``age_us`` (7,)
    microseconds between a sample's arrival and ``capture_time_ns``; ``strain`` (S,)
    values in [0, 1]; times are ``time.monotonic_ns()`` of the bridge's machine.
    """

    sequence: int = 0
    capture_time_ns: int = 0
    sent_time_ns: int = 0
    positions: np.ndarray = field(default_factory=_empty_positions)
    orientations: np.ndarray = field(default_factory=_empty_orientations)
    status: np.ndarray = field(
        default_factory=lambda: np.full(len(POINT_NAMES), STATUS_ABSENT, dtype=np.uint8)
    )
    age_us: np.ndarray = field(default_factory=lambda: np.zeros(len(POINT_NAMES), np.uint32))
    strain: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))
    strain_status: int = STATUS_ABSENT
    camera: CameraState | None = None

    @property
    def valid(self) -> np.ndarray:
        """(7,) bool: points whose values can be used (ok or warning)."""
        return self.status <= STATUS_WARNING


def encode(frame: Frame) -> bytes:
    """The datagram for ``frame`` (points with status ABSENT are left out)."""
    carried = [i for i in range(len(POINT_NAMES)) if frame.status[i] != STATUS_ABSENT]
    strain = np.asarray(frame.strain, dtype=np.float32)
    has_strain = frame.strain_status != STATUS_ABSENT
    n_strain = len(strain) if has_strain else 0
    if n_strain > 64:
        raise WireError(f"{n_strain} strain channels; at most 64 fit a v1 datagram")
    length = (
        HEADER.size
        + POINT.size * len(carried)
        + ((STRAIN_HEADER.size + 4 * n_strain) if has_strain else 0)
        + (CAMERA.size if frame.camera is not None else 0)
        + CRC.size
    )
    flags = FLAG_CAMERA if frame.camera is not None else 0
    parts = [
        HEADER.pack(
            MAGIC,
            VERSION,
            flags,
            length,
            frame.sequence & 0xFFFFFFFF,
            frame.capture_time_ns,
            frame.sent_time_ns,
            len(carried),
            n_strain if has_strain else 0xFF,
            0,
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


def decode(datagram: bytes | bytearray | memoryview) -> Frame:
    """Check and decode one datagram; raises :class:`WireError` naming what is wrong."""
    data = bytes(datagram)
    if len(data) < HEADER.size + CRC.size:
        raise WireError(
            f"datagram is {len(data)} bytes; a v1 frame has at least {HEADER.size + CRC.size}"
        )
    if len(data) > MAX_DATAGRAM:
        raise WireError(f"datagram is {len(data)} bytes; a v1 frame has at most {MAX_DATAGRAM}")
    (magic, version, flags, length, sequence, capture, sent, n_points, n_strain, _) = (
        HEADER.unpack_from(data, 0)
    )
    if magic != MAGIC:
        raise WireError(f"bytes 0-3 are {magic!r}; expected {MAGIC!r} (not a Lucy frame)")
    if version != VERSION:
        raise WireError(f"byte 4 (version) is {version}; this decoder reads version {VERSION}")
    if length != len(data):
        raise WireError(f"bytes 6-7 (length) say {length}; the datagram has {len(data)} bytes")
    (crc,) = CRC.unpack_from(data, len(data) - CRC.size)
    if crc != zlib.crc32(data[: -CRC.size]):
        raise WireError(f"CRC-32 at byte {len(data) - CRC.size} does not match the datagram")
    has_strain = n_strain != 0xFF
    expected = (
        HEADER.size
        + POINT.size * n_points
        + ((STRAIN_HEADER.size + 4 * n_strain) if has_strain else 0)
        + (CAMERA.size if flags & FLAG_CAMERA else 0)
        + CRC.size
    )
    if expected != len(data):
        raise WireError(
            f"byte 28-29 (counts: {n_points} points, {n_strain} strain) imply {expected} bytes; "
            f"the datagram has {len(data)}"
        )
    frame = Frame(sequence=sequence, capture_time_ns=capture, sent_time_ns=sent)
    offset = HEADER.size
    for _ in range(n_points):
        (point_id, status, _, px, py, pz, qw, qx, qy, qz, age) = POINT.unpack_from(data, offset)
        if point_id >= len(POINT_NAMES):
            raise WireError(f"byte {offset} (point id) is {point_id}; expected 0..6")
        if status > STATUS_LOST:
            raise WireError(f"byte {offset + 1} (status) is {status}; expected 0..3")
        frame.positions[point_id] = (px, py, pz)
        frame.orientations[point_id] = (qw, qx, qy, qz)
        frame.status[point_id] = status
        frame.age_us[point_id] = age
        offset += POINT.size
    if has_strain:
        (frame.strain_status, _, _) = STRAIN_HEADER.unpack_from(data, offset)
        offset += STRAIN_HEADER.size
        frame.strain = np.frombuffer(data, dtype="<f4", count=n_strain, offset=offset).copy()
        offset += 4 * n_strain
    if flags & FLAG_CAMERA:
        (cid, status, _, pan, tilt, roll, x, y, z, zoom, focus, user, _) = CAMERA.unpack_from(
            data, offset
        )
        frame.camera = CameraState(cid, status, pan, tilt, roll, (x, y, z), zoom, focus, user)
    return frame


class SequenceTracker:
    """Counts lost, repeated and late frames from their 32-bit sequence numbers.

    Feed every decoded sequence number to :meth:`update`; it returns True for a frame that
    is newer than every one seen (the one to show) and False for a late or repeated one.
    """

    def __init__(self) -> None:
        self.last: int | None = None
        self.received = 0
        self.lost = 0  # gaps: frames never seen (may be corrected by late arrivals)
        self.late = 0
        self.repeated = 0

    def update(self, sequence: int) -> bool:
        self.received += 1
        if self.last is None:
            self.last = sequence
            return True
        delta = (sequence - self.last) & 0xFFFFFFFF
        if delta == 0:
            self.repeated += 1
            return False
        if delta >= 0x80000000:  # behind the newest: arrived late (reordered)
            self.late += 1
            self.lost = max(0, self.lost - 1)
            return False
        self.lost += delta - 1
        self.last = sequence
        return True
