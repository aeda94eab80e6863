"""The frame assembler: the newest sample of every device, made into wire frames.

Readers hand over studio-frame samples as they arrive (from their own threads); the clock
device's cycle completing makes a frame at once, so the delay from the last byte of a
tracker record to the datagram is one conversion and one ``sendto``. A point that has not
been refreshed for ``stale_after_s`` is marked stale; a device that is disconnected has
its points marked lost. A non-finite value is never taken: the update is refused and its
reason counted in :attr:`Assembler.refused` (the parsers' plausibility checks should
have caught it; this is the last line before the wire), nor a position farther than
:data:`STUDIO_RANGE_M` from the studio origin.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ..common import plausibility, wire
from ..common.body import POINT_COUNT, STRAIN_CHANNEL_COUNT
from ..common.timecode import Timecode

N_POINTS = POINT_COUNT
N_STRAIN = STRAIN_CHANNEL_COUNT
STUDIO_RANGE_M = plausibility.STUDIO_VOLUME_M
"""The farthest a point may be from the studio origin (m, 100): a transmitter within
50 m (``placement.MAX_TRANSMITTER_DISTANCE_M``) plus the farthest device's reach. The
add-on's decoder holds every frame to the same volume (``common/plausibility.py``), so a
point the bridge sends is one the receiver takes."""


class Assembler:
    def __init__(self, *, stale_after_s: float = 0.25, strain_slots: int = N_STRAIN) -> None:
        self.stale_after_ns = int(stale_after_s * 1e9)
        self._lock = threading.Lock()
        self.positions = np.zeros((N_POINTS, 3))
        self.orientations = np.tile([1.0, 0.0, 0.0, 0.0], (N_POINTS, 1))
        self.device_status = np.full(N_POINTS, wire.STATUS_ABSENT, dtype=np.uint8)
        self.arrival_ns = np.zeros(N_POINTS, dtype=np.int64)
        self.carried = np.zeros(N_POINTS, dtype=bool)  # some device is configured for it
        self.strain = np.zeros(strain_slots, dtype=np.float32)
        self.strain_arrival_ns = 0
        self.strain_status = wire.STATUS_ABSENT
        self.camera: wire.CameraState | None = None
        self.camera_arrival_ns = 0
        self.sequence = 0
        self.refused: dict[str, int] = {}

    def _refuse(self, reason: str) -> None:
        self.refused[reason] = self.refused.get(reason, 0) + 1

    def expect_points(self, points) -> None:
        """Points some device will carry: they are in every frame, LOST until first seen."""
        with self._lock:
            for p in points:
                self.carried[p] = True
                if self.device_status[p] == wire.STATUS_ABSENT:
                    self.device_status[p] = wire.STATUS_LOST

    def expect_strain(self) -> None:
        with self._lock:
            if self.strain_status == wire.STATUS_ABSENT:
                self.strain_status = wire.STATUS_LOST

    def expect_camera(self) -> None:
        with self._lock:
            if self.camera is None:
                self.camera = wire.CameraState(status=wire.STATUS_LOST)

    def update_point(self, point, position, orientation, status, arrival_ns) -> None:
        with self._lock:
            if position is not None and not np.isfinite(position).all():
                self._refuse("non-finite position")
                return
            if orientation is not None and not np.isfinite(orientation).all():
                self._refuse("non-finite orientation")
                return
            if position is not None and np.dot(position, position) > STUDIO_RANGE_M**2:
                self._refuse("position outside the studio")
                return
            if position is not None:
                self.positions[point] = position
            if orientation is not None:
                self.orientations[point] = orientation
            self.device_status[point] = status
            self.arrival_ns[point] = arrival_ns
            self.carried[point] = True

    def update_points(self, positions, orientations, valid, arrival_ns) -> None:
        """All seven at once (a performer source): arrays (7, 3), (7, 4), (7,)."""
        positions = np.asarray(positions, dtype=float)
        orientations = np.asarray(orientations, dtype=float)
        valid = np.asarray(valid, dtype=bool)
        finite = np.isfinite(positions).all(axis=1) & np.isfinite(orientations).all(axis=1)
        with np.errstate(invalid="ignore", over="ignore"):
            inside = (positions * positions).sum(axis=1) <= STUDIO_RANGE_M**2
        with self._lock:
            refused = int((valid & ~finite).sum())
            if refused:
                self.refused["non-finite point"] = self.refused.get("non-finite point", 0) + refused
            outside = int((valid & finite & ~inside).sum())
            if outside:
                self.refused["point outside the studio"] = (
                    self.refused.get("point outside the studio", 0) + outside
                )
            use = valid & finite & inside
            # Invalid readings may hold anything (NaN included): only usable ones are kept.
            self.positions[use] = positions[use]
            self.orientations[use] = orientations[use]
            self.device_status[:] = np.where(use, wire.STATUS_OK, wire.STATUS_LOST)
            self.arrival_ns[:] = arrival_ns
            self.carried[:] = True

    def update_strain(self, slots, values, arrival_ns) -> None:
        """Strain values in [0, 1]; ``slots`` maps each value to a strain slot (-1 skips).
        Values landing on the same slot (ring and little finger) are averaged."""
        with self._lock:
            if not np.isfinite(np.asarray(values, dtype=float)).all():
                self._refuse("non-finite strain")
                return
            sums: dict[int, list[float]] = {}
            for slot, value in zip(slots, values, strict=False):
                if 0 <= slot < len(self.strain):
                    sums.setdefault(slot, []).append(value)
            for slot, group in sums.items():
                self.strain[slot] = sum(group) / len(group)
            self.strain_arrival_ns = arrival_ns
            self.strain_status = wire.STATUS_OK

    def update_camera(self, camera: wire.CameraState, arrival_ns) -> None:
        with self._lock:
            values = (camera.pan, camera.tilt, camera.roll, *camera.position)
            if not np.isfinite(np.asarray(values, dtype=float)).all():
                self._refuse("non-finite camera value")
                return
            self.camera = camera
            self.camera_arrival_ns = arrival_ns

    def device_lost(self, points, strain: bool = False, camera: bool = False) -> None:
        with self._lock:
            for p in points:
                self.device_status[p] = wire.STATUS_LOST
            if strain:
                self.strain_status = wire.STATUS_LOST
            if camera and self.camera is not None:
                self.camera.status = wire.STATUS_LOST

    def frame(
        self,
        capture_ns: int | None = None,
        *,
        studio_time_ns: int | None = None,
        timecode: Timecode | None = None,
        performer: int = 0,
        sequence: int | None = None,
    ) -> wire.Frame:
        """A frame of the newest values, numbered, stamped ``capture_ns`` (monotonic ns),
        with the studio clock's ``studio_time_ns`` (ns since the Unix epoch) and
        ``timecode`` for that instant (``bridge/studio_clock.py``) and the ``performer``
        id (0: the first or only performer). ``sequence``: the frame's number when the
        caller counts the stream (several performers' assemblers on one stream, each
        frame its own number); None numbers it from this assembler's own count."""
        capture = time.monotonic_ns() if capture_ns is None else capture_ns
        with self._lock:
            status = self.device_status.copy()
            age_ns = np.maximum(capture - self.arrival_ns, 0)
            stale = (status <= wire.STATUS_WARNING) & (age_ns > self.stale_after_ns)
            status[stale] = wire.STATUS_STALE
            status[~self.carried] = wire.STATUS_ABSENT
            strain_status = self.strain_status
            if (
                strain_status == wire.STATUS_OK
                and capture - self.strain_arrival_ns > self.stale_after_ns
            ):
                strain_status = wire.STATUS_STALE
            camera = None
            if self.camera is not None:
                camera = wire.CameraState(**vars(self.camera))
                if (
                    camera.status == wire.STATUS_OK
                    and capture - self.camera_arrival_ns > self.stale_after_ns
                ):
                    camera.status = wire.STATUS_STALE
            frame = wire.Frame(
                sequence=self.sequence if sequence is None else sequence,
                capture_time_ns=capture,
                positions=self.positions.copy(),
                orientations=self.orientations.copy(),
                status=status,
                age_us=np.minimum(age_ns // 1000, 0xFFFFFFFF).astype(np.uint32),
                strain=self.strain.copy(),
                strain_status=strain_status,
                camera=camera,
                studio_time_ns=studio_time_ns,
                timecode=timecode,
                performer=performer,
            )
            if sequence is None:
                self.sequence = (self.sequence + 1) & 0xFFFFFFFF
        return frame
