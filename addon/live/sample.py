"""Time alignment: the newest frames in a bounded ring, and the frame at any capture time
interpolated between the two frames that bracket it.

Times are the bridge's capture clock: ``time.monotonic_ns()`` of the bridge's machine, in
nanoseconds (see ``docs/wire-format.md``). Positions are metres in the studio frame
(Blender axes), orientations unit quaternions (w, x, y, z) sensor -> studio, strain raw
values in [0, 1], camera angles degrees (FreeD meaning), zoom and focus raw encoder counts.

Nothing here is thread-safe on its own: :class:`~.receiver.LiveReceiver` holds its lock
around every :class:`FrameRing` call, and frames are never modified once in the ring, so
interpolation runs outside the lock on the two frames it was handed.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, replace

import numpy as np

from ...common import rotation_floats as rotations
from ...common import wire
from ...common.body import POINT_COUNT, SensorSamples
from ...common.timecode import Timecode

DEFAULT_HORIZON_S = 2.0
DEFAULT_CAPACITY = 1024  # 2 s at 500 frames/s; bounds memory whatever arrives


@dataclass(frozen=True)
class LiveCamera:
    """The studio camera at one moment (same fields and meaning as :class:`wire.CameraState`).

    ``pan``, ``tilt``, ``roll`` degrees (FreeD: pan from +Y, clockwise seen from above;
    tilt positive up; roll clockwise seen from behind); ``position`` metres, studio frame;
    ``zoom`` and ``focus`` raw encoder counts, as floats because they are interpolated
    (the add-on's lens tables map them to focal length and focus distance); ``status`` a
    wire status (``wire.STATUS_OK`` ...). ``pose_time_ns`` is the capture time the pose was
    sampled at and ``lens_time_ns`` the one the lens was (they differ when the tick asks
    for separate pose and lens delays).
    """

    camera_id: int
    status: int
    pan: float
    tilt: float
    roll: float
    position: tuple[float, float, float]
    zoom: float
    focus: float
    user: int
    pose_time_ns: int
    lens_time_ns: int

    @property
    def valid(self) -> bool:
        """Whether the values can be used (status ok or warning)."""
        return self.status <= wire.STATUS_WARNING

    def with_lens_of(self, other: LiveCamera) -> LiveCamera:
        """This pose with ``other``'s zoom and focus (sampled at another capture time)."""
        return replace(self, zoom=other.zoom, focus=other.focus, lens_time_ns=other.lens_time_ns)

    def to_camera_state(self) -> wire.CameraState:
        """As a :class:`wire.CameraState` (zoom and focus rounded to whole counts)."""
        return wire.CameraState(
            camera_id=self.camera_id,
            status=self.status,
            pan=self.pan,
            tilt=self.tilt,
            roll=self.roll,
            position=self.position,
            zoom=round(self.zoom),
            focus=round(self.focus),
            user=self.user,
        )


@dataclass(frozen=True)
class LiveSample:
    """The body (and camera) at one capture time, interpolated from the ring.

    ``capture_time_ns`` is the time asked for (bridge capture clock, ns). Arrays are
    indexed by :data:`lucy_live.common.body.BODY_POINTS`: ``positions`` (7, 3) metres,
    ``orientations`` (7, 4) unit quaternions (w, x, y, z), ``valid`` (7,) bool,
    ``status`` (7,) wire status of what was used, ``held`` (7,) bool: the point was valid
    in only one of the two bracketing frames, whose value it holds (not interpolated).
    ``strain`` (S,) raw [0, 1] (zeros when ``strain_valid`` is False). ``camera`` is None
    when neither bracketing frame carries the camera.

    ``before_sequence`` / ``after_sequence`` are the bracketing frames' sequence numbers
    and ``fraction`` in [0, 1] how far between them the time lies. ``clamped`` is True
    when the time is outside the ring (older than its oldest frame or newer than its
    newest): the nearest frame is returned as it is, never extrapolated.

    From wire v2 frames (None, None and 0 from v1 ones): ``studio_time_ns`` is the time
    asked for on the studio clock (ns since the Unix epoch), linear between the two
    frames' studio times, None unless both have one; ``timecode`` and ``performer`` are
    the nearer frame's (a timecode is a frame's label: it is not interpolated).
    """

    capture_time_ns: int
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    status: np.ndarray
    held: np.ndarray
    strain: np.ndarray
    strain_valid: bool
    camera: LiveCamera | None
    before_sequence: int
    after_sequence: int
    fraction: float
    clamped: bool
    studio_time_ns: int | None = None
    timecode: Timecode | None = None
    performer: int = 0

    def to_sensor_samples(self) -> SensorSamples:
        """As :class:`lucy_live.common.body.SensorSamples` with N = 1 (``times_s``: the capture
        time in seconds of the bridge's monotonic clock)."""
        return SensorSamples(
            times_s=np.array([self.capture_time_ns / 1e9]),
            positions=self.positions[None],
            orientations=self.orientations[None],
            valid=self.valid[None],
            strain=self.strain[None],
        )

    def with_camera(self, camera: LiveCamera | None) -> LiveSample:
        return replace(self, camera=camera)


def _usable(status) -> np.ndarray | bool:
    return status <= wire.STATUS_WARNING


def _angle_between(a: float, b: float, fraction: float) -> float:
    """Degrees from ``a`` towards ``b`` along the shorter way round (a head panning
    through 180 degrees must not swing back through 0 for one frame)."""
    step = (b - a + 180.0) % 360.0 - 180.0
    return a + fraction * step


def interpolate_cameras(
    a: wire.CameraState | None,
    b: wire.CameraState | None,
    fraction: float,
    capture_time_ns: int,
) -> LiveCamera | None:
    """The camera ``fraction`` of the way from ``a`` to ``b``: angles along the shorter
    arc, position, zoom and focus linear. When only one is valid (status ok or warning)
    it is held; when neither is, the nearer one is returned with its status."""
    if a is None and b is None:
        return None
    a_ok = a is not None and _usable(a.status)
    b_ok = b is not None and _usable(b.status)
    if a_ok and b_ok:
        u = fraction
        position = tuple(
            float(pa + u * (pb - pa)) for pa, pb in zip(a.position, b.position, strict=True)
        )
        return LiveCamera(
            camera_id=a.camera_id,
            status=max(a.status, b.status),
            pan=_angle_between(a.pan, b.pan, u),
            tilt=_angle_between(a.tilt, b.tilt, u),
            roll=_angle_between(a.roll, b.roll, u),
            position=position,
            zoom=a.zoom + u * (b.zoom - a.zoom),
            focus=a.focus + u * (b.focus - a.focus),
            user=a.user if u < 0.5 else b.user,
            pose_time_ns=capture_time_ns,
            lens_time_ns=capture_time_ns,
        )
    if a_ok or b_ok:
        chosen = a if a_ok else b
    elif a is None or b is None:
        chosen = a if a is not None else b
    else:
        chosen = a if fraction < 0.5 else b
    return LiveCamera(
        camera_id=chosen.camera_id,
        status=chosen.status,
        pan=float(chosen.pan),
        tilt=float(chosen.tilt),
        roll=float(chosen.roll),
        position=tuple(float(v) for v in chosen.position),
        zoom=float(chosen.zoom),
        focus=float(chosen.focus),
        user=chosen.user,
        pose_time_ns=capture_time_ns,
        lens_time_ns=capture_time_ns,
    )


def interpolate_frames(
    a: wire.Frame,
    b: wire.Frame,
    fraction: float,
    capture_time_ns: int,
    *,
    clamped: bool = False,
    studio_time_ns: int | None = None,
) -> LiveSample:
    """The frame ``fraction`` (0 = ``a``, 1 = ``b``) of the way from ``a`` to ``b``.

    Positions and strain linear, orientations slerp along the shorter arc (the two
    quaternions' hemispheres are matched first), the camera per
    :func:`interpolate_cameras`. A point valid in only one frame holds that frame's value
    (``held``); a point valid in neither is invalid, with the nearer frame's values.
    ``studio_time_ns``: the studio time asked for, when the frames were found by studio
    time (else it is interpolated between the two frames' studio times).
    """
    u = float(min(max(fraction, 0.0), 1.0))
    same = a is b
    # One frame of seven points, on Python floats: a tick pays numpy's per-call cost for
    # every operation on arrays this small, and more when its caches are cold.
    warning = wire.STATUS_WARNING
    a_status, b_status = a.status.tolist(), b.status.tolist()
    a_positions, b_positions = a.positions.tolist(), b.positions.tolist()
    a_rotations, b_rotations = a.orientations.tolist(), b.orientations.tolist()
    positions, orientations, status, valid, held = [], [], [], [], []
    for i in range(POINT_COUNT):
        a_ok, b_ok = a_status[i] <= warning, b_status[i] <= warning
        if a_ok and b_ok and not same:
            pa, pb = a_positions[i], b_positions[i]
            positions.append(
                (
                    pa[0] + u * (pb[0] - pa[0]),
                    pa[1] + u * (pb[1] - pa[1]),
                    pa[2] + u * (pb[2] - pa[2]),
                )
            )
            orientations.append(
                rotations.quat_slerp(tuple(a_rotations[i]), tuple(b_rotations[i]), u)
            )
            status.append(max(a_status[i], b_status[i]))
        elif not a_ok and (b_ok or u >= 0.5):  # b alone is valid, or neither and b is nearer
            positions.append(b_positions[i])
            orientations.append(b_rotations[i])
            status.append(b_status[i])
        else:  # a alone is valid (or both, in one frame), or neither and a is nearer
            positions.append(a_positions[i])
            orientations.append(a_rotations[i])
            status.append(a_status[i])
        valid.append(a_ok or b_ok)
        held.append(a_ok != b_ok and not same)

    a_strain, b_strain = a.strain.tolist(), b.strain.tolist()  # float32 values, as floats
    strain_a_ok = bool(a.strain_status <= warning) and len(a_strain) > 0
    strain_b_ok = bool(b.strain_status <= warning) and len(b_strain) > 0
    if strain_a_ok and strain_b_ok and len(a_strain) == len(b_strain):
        strain = np.array([x + u * (y - x) for x, y in zip(a_strain, b_strain, strict=True)])
    elif strain_a_ok or strain_b_ok:
        strain = np.array(a_strain if strain_a_ok else b_strain, dtype=float)
    else:
        strain = np.zeros(max(len(a_strain), len(b_strain)))
    nearer = a if same or u < 0.5 else b
    studio = studio_time_ns
    if studio is None and a.studio_time_ns is not None and b.studio_time_ns is not None:
        studio = a.studio_time_ns + round(u * (b.studio_time_ns - a.studio_time_ns))
    return LiveSample(
        capture_time_ns=int(capture_time_ns),
        positions=np.array(positions, dtype=float),
        orientations=np.array(orientations, dtype=float),
        valid=np.array(valid, dtype=bool),
        status=np.array(status, dtype=np.uint8),
        held=np.array(held, dtype=bool),
        strain=strain,
        strain_valid=strain_a_ok or strain_b_ok,
        camera=interpolate_cameras(a.camera, b.camera, u, int(capture_time_ns)),
        before_sequence=a.sequence,
        after_sequence=b.sequence,
        fraction=0.0 if same else u,
        clamped=clamped,
        studio_time_ns=studio,
        timecode=nearer.timecode,
        performer=nearer.performer,
    )


Bracket = tuple[wire.Frame, wire.Frame, float, bool]
"""(before, after, fraction, clamped): the two frames around a time (see FrameRing)."""


class FrameRing:
    """The newest frames, ordered by (unwrapped) sequence number, bounded two ways: at
    most ``capacity`` frames, and none more than ``horizon_s`` seconds of capture time
    older than the newest. Late frames are inserted where they belong, so a reordered
    datagram still serves interpolation."""

    def __init__(
        self, capacity: int = DEFAULT_CAPACITY, horizon_s: float = DEFAULT_HORIZON_S
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1 frame, got {capacity}")
        self.capacity = capacity
        self.horizon_ns = int(horizon_s * 1e9)
        self._keys: list[int] = []
        self._captures: list[int] = []
        self._studios: list[int] = []  # studio times (ns), STUDIO_TIME_NONE for v1 frames
        self._frames: list[wire.Frame] = []

    def __len__(self) -> int:
        return len(self._frames)

    def clear(self) -> None:
        self._keys.clear()
        self._captures.clear()
        self._studios.clear()
        self._frames.clear()

    @property
    def newest(self) -> wire.Frame | None:
        return self._frames[-1] if self._frames else None

    @property
    def oldest(self) -> wire.Frame | None:
        return self._frames[0] if self._frames else None

    def insert(self, key: int, frame: wire.Frame) -> None:
        """Add ``frame`` with its unwrapped sequence number ``key`` (a key already held is
        ignored), then drop the oldest frames beyond the two bounds."""
        keys = self._keys
        studio = frame.studio_time_ns
        studio = wire.STUDIO_TIME_NONE if studio is None else studio
        if not keys or key > keys[-1]:
            keys.append(key)
            self._captures.append(frame.capture_time_ns)
            self._studios.append(studio)
            self._frames.append(frame)
        else:
            index = bisect.bisect_left(keys, key)
            if index < len(keys) and keys[index] == key:
                return
            keys.insert(index, key)
            self._captures.insert(index, frame.capture_time_ns)
            self._studios.insert(index, studio)
            self._frames.insert(index, frame)
        excess = len(keys) - self.capacity
        newest_capture = max(self._captures[-1], frame.capture_time_ns)
        expired = bisect.bisect_left(self._captures, newest_capture - self.horizon_ns)
        drop = min(max(excess, expired), len(keys) - 1)
        if drop > 0:
            del keys[:drop]
            del self._captures[:drop]
            del self._studios[:drop]
            del self._frames[:drop]

    def captured_after(self, capture_time_ns: int | None) -> list[wire.Frame]:
        """The frames held that were captured after ``capture_time_ns`` (ns, the bridge's
        capture clock; None: every frame held), oldest first."""
        if capture_time_ns is None:
            return list(self._frames)
        return self._frames[bisect.bisect_right(self._captures, capture_time_ns) :]

    def bracket(self, capture_time_ns: int) -> Bracket | None:
        """(before, after, fraction, clamped) for a capture time, or None when empty.

        ``before`` is the newest frame captured at or before the time and ``after`` the
        next one; outside the ring both are the nearest frame and ``clamped`` is True.
        """
        return self._bracket(self._captures, capture_time_ns)

    def bracket_studio(self, studio_time_ns: int) -> Bracket | None:
        """As :meth:`bracket` for a studio time (ns since the Unix epoch, as wire v2 frames
        carry): the same answer on every machine that holds the same frames, whatever its
        monotonic clock. None when empty or when the newest frame has no studio time (v1)."""
        studios = self._studios
        if not studios or studios[-1] == wire.STUDIO_TIME_NONE:
            return None
        return self._bracket(studios, studio_time_ns)

    def _bracket(self, times: list[int], time_ns: int) -> Bracket | None:
        if not times:
            return None
        index = bisect.bisect_right(times, time_ns)
        if index == 0:
            first = self._frames[0]
            return first, first, 0.0, True
        before_time = times[index - 1]
        if before_time == time_ns:
            frame = self._frames[index - 1]
            return frame, frame, 0.0, False
        if index == len(times):
            last = self._frames[-1]
            return last, last, 0.0, True
        after_time = times[index]
        span = after_time - before_time
        fraction = (time_ns - before_time) / span if span > 0 else 0.0
        return self._frames[index - 1], self._frames[index], fraction, False

    def studio_span(self) -> tuple[int, int] | None:
        """(oldest, newest) studio times (ns) held, None when empty or v1 frames."""
        studios = self._studios
        if not studios or studios[0] == wire.STUDIO_TIME_NONE:
            return None
        return studios[0], studios[-1]

    def capture_span_ns(self) -> int:
        """Capture time from the oldest to the newest frame held (0 when fewer than 2)."""
        return self._captures[-1] - self._captures[0] if len(self._captures) >= 2 else 0
