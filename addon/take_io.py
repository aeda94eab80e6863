"""Takes as arrays: the bridge's take file turned into what the core and the bake use.

No bpy here. The take format and the wire decoder sit in the layer below both programs
(``common.take``, ``common.wire``); the bridge writes and the add-on reads through the
same modules, so the two can never disagree about a byte.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common import take as take_file
from ..common import wire
from ..common.timecode import Timecode

CAMERA_FIELDS = ("pan", "tilt", "roll", "x", "y", "z", "zoom", "focus")
"""Columns of :attr:`TakeArrays.camera`: degrees (FreeD meaning), metres, raw counts."""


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
        tail = f" ({'; '.join(damage)})" if damage else ""
        return f"{self.path.name}: {len(self.times_s)} frames, {self.duration_s:.2f} s{tail}"


def load_take(path: str | Path) -> TakeArrays:
    """Read a take (a crash-cut one too: every complete frame) into arrays.

    Raises ``common.take.TakeError`` naming the file when it is not a usable take.
    """
    path = Path(path)
    take = take_file.load(path, decode_frames=False)
    batch = wire.decode_batch(take.datagrams)
    take.report.bad_frames += len(batch.rejected)
    take.report.frames = len(batch)
    if len(batch) < 2:
        raise take_file.TakeError(f"{path}: {len(batch)} complete frame(s); a bake needs 2")
    times = batch.capture_time_ns
    if (np.diff(times) >= 0).all():  # recorded in capture order (the usual take)

        def ordered(array):  # a stable sort would not move anything: no copy
            return array

    else:
        order = np.argsort(times, kind="stable")

        def ordered(array):
            return array[order]

    times = ordered(times)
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
    )
