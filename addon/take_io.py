"""Takes as arrays: the bridge's take file turned into what the core and the bake use.

No bpy here. The take format and the wire decoder belong to the bridge (``bridge.take``,
``bridge.wire``); the add-on reads them through the same modules so the two can never
disagree about a byte.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bridge import take as take_file
from ..bridge import wire

CAMERA_FIELDS = ("pan", "tilt", "roll", "x", "y", "z", "zoom", "focus")
"""Columns of :attr:`TakeArrays.camera`: degrees (FreeD meaning), metres, raw counts."""


@dataclass
class TakeArrays:
    """Every complete frame of a take, as arrays in capture-time order.

    ``times_s`` (F,) seconds from the first frame (bridge monotonic capture time);
    ``positions`` (F, 7, 3) metres and ``orientations`` (F, 7, 4) (w, x, y, z) in the
    studio frame, Blender axes, indexed by :data:`bridge.wire.POINT_NAMES`; ``valid``
    (F, 7); ``strain`` (F, C) raw [0, 1] (C = 0 when the take has none); ``camera``
    (F, 8) per :data:`CAMERA_FIELDS` or None; ``camera_valid`` (F,) bool or None.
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
    report: take_file.TakeReport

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
        tail = f" ({'; '.join(damage)})" if damage else ""
        return f"{self.path.name}: {len(self.times_s)} frames, {self.duration_s:.2f} s{tail}"


def load_take(path: str | Path) -> TakeArrays:
    """Read a take (a crash-cut one too: every complete frame) into arrays.

    Raises ``bridge.take.TakeError`` naming the file when it is not a usable take.
    """
    path = Path(path)
    take = take_file.load(path)
    frames = take.frames
    if len(frames) < 2:
        raise take_file.TakeError(f"{path}: {len(frames)} complete frame(s); a bake needs 2")
    frames = sorted(frames, key=lambda f: f.capture_time_ns)
    count = len(frames)
    times = np.array([f.capture_time_ns for f in frames], dtype=np.int64)
    positions = np.stack([f.positions for f in frames]).astype(float)
    orientations = np.stack([f.orientations for f in frames]).astype(float)
    valid = np.stack([f.valid for f in frames])
    strain_width = max((len(f.strain) for f in frames), default=0)
    strain = np.zeros((count, strain_width))
    for i, f in enumerate(frames):
        if f.strain_status != wire.STATUS_ABSENT and len(f.strain):
            strain[i, : len(f.strain)] = f.strain
    camera = camera_valid = None
    if any(f.camera is not None for f in frames):
        camera = np.zeros((count, len(CAMERA_FIELDS)))
        camera_valid = np.zeros(count, dtype=bool)
        for i, f in enumerate(frames):
            c = f.camera
            if c is not None:
                camera[i] = (c.pan, c.tilt, c.roll, *c.position, c.zoom, c.focus)
                camera_valid[i] = c.status <= wire.STATUS_WARNING
    return TakeArrays(
        path,
        take.header,
        (times - times[0]) / 1e9,
        positions,
        orientations,
        valid,
        strain,
        camera,
        camera_valid,
        take.report,
    )
