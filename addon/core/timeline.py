"""Resample captured frames onto a scene frame rate by capture time (numpy only).

Frames from the bridge carry the bridge's monotonic capture time; their arrival time in
Blender is irrelevant. A take is resampled onto the scene's regular frame grid: linear
interpolation for positions and scalars, normalised linear interpolation (nlerp, on
sign-aligned quaternions) for orientations. Gaps — stretches with no valid sample for a
sensor, or with no frame at all — are interpolated across and reported, so an animator
knows which frames are invented.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...common import rotation_arrays as quat
from .pose_space import continuous_quaternions


@dataclass(frozen=True)
class Gap:
    """A stretch without data, in seconds from the take's first frame."""

    start_s: float
    end_s: float
    what: str  # "all" (no frames) or a sensor name

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass
class ResampleReport:
    """What resampling found: the gaps it bridged, and the frames it made."""

    gaps: list[Gap] = field(default_factory=list)
    source_frames: int = 0
    output_frames: int = 0
    duplicate_times: int = 0

    def describe(self) -> str:
        if not self.gaps:
            return f"{self.source_frames} frames resampled to {self.output_frames}, no gaps"
        worst = max(self.gaps, key=lambda g: g.duration_s)
        return (
            f"{self.source_frames} frames resampled to {self.output_frames}; "
            f"{len(self.gaps)} gap(s) interpolated, longest {worst.duration_s * 1000:.0f} ms "
            f"({worst.what}, at {worst.start_s:.2f} s)"
        )


def frame_grid(times_s: np.ndarray, fps: float) -> np.ndarray:
    """Regular sample times (s, from the first capture) covering the capture span."""
    times_s = np.asarray(times_s, dtype=float)
    span = times_s[-1] - times_s[0]
    count = int(np.floor(span * fps + 1e-9)) + 1
    return np.arange(count) / fps


def find_gaps(times_s: np.ndarray, valid: np.ndarray | None, names, threshold_s: float) -> list:
    """Gaps longer than ``threshold_s`` between frames, and per sensor between valid samples.

    ``times_s`` (F,) from the first frame; ``valid`` (F, S) bool or None.
    """
    gaps = []
    dt = np.diff(times_s)
    for i in np.nonzero(dt > threshold_s)[0]:
        gaps.append(Gap(float(times_s[i]), float(times_s[i + 1]), "all"))
    if valid is not None:
        for s, name in enumerate(names):
            good = np.nonzero(valid[:, s])[0]
            if len(good) == 0:
                gaps.append(Gap(float(times_s[0]), float(times_s[-1]), name))
                continue
            holes = np.nonzero(np.diff(times_s[good]) > threshold_s)[0]
            gaps.extend(
                Gap(float(times_s[good[h]]), float(times_s[good[h + 1]]), name) for h in holes
            )
    return gaps


def _interp_columns(grid: np.ndarray, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of every column of ``values`` (F, K) onto ``grid``."""
    index = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, len(times) - 2)
    t0, t1 = times[index], times[index + 1]
    w = np.clip((grid - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0, 1.0)[:, None]
    return values[index] * (1.0 - w) + values[index + 1] * w


class Resampler:
    """:func:`resample` prepared once for a take, then evaluated block by block.

    Sorting, dropping repeated capture times, finding gaps and making each sensor's
    quaternions sign-continuous are done on the take's own samples (small: the take as
    recorded); :meth:`block` interpolates any stretch of the output grid, so a long take
    is resampled in bounded memory, and every block holds exactly the samples the whole
    grid would (interpolation is per output sample). Arguments as :func:`resample`.
    """

    def __init__(
        self,
        times_s: np.ndarray,
        positions: np.ndarray,
        orientations: np.ndarray,
        valid: np.ndarray,
        fps: float,
        *,
        extra: np.ndarray | None = None,
        names=(),
        gap_threshold_s: float | None = None,
        at_times_s: np.ndarray | None = None,
    ) -> None:
        times_s = np.asarray(times_s, dtype=float)
        if len(times_s) < 2:
            raise ValueError(f"resampling needs at least 2 frames, got {len(times_s)}")
        order = np.argsort(times_s, kind="stable")
        origin = times_s[order[0]]
        times_s = times_s[order] - origin
        keep = np.concatenate([[True], np.diff(times_s) > 0])  # drop repeated capture times
        report = ResampleReport(source_frames=len(times_s), duplicate_times=int((~keep).sum()))
        times_s = times_s[keep]
        # The samples in that order without the repeats: the arrays themselves when that
        # changes nothing (a take as read), not two copies of each.
        picked = None if keep.all() and (order == np.arange(len(order))).all() else order[keep]

        def pick(values, dtype=float):
            values = np.asarray(values, dtype=dtype)
            return values if picked is None else values[picked]

        positions = pick(positions)
        orientations = pick(orientations)
        valid = pick(valid, bool)
        if at_times_s is None:
            grid = frame_grid(times_s, fps)
        else:
            grid = np.asarray(at_times_s, dtype=float) - origin
        threshold = gap_threshold_s if gap_threshold_s is not None else 2.5 / fps
        report.gaps = find_gaps(
            times_s, valid, names or [str(i) for i in range(valid.shape[1])], threshold
        )
        report.output_frames = len(grid)
        self.grid = grid
        self.report = report
        # Per sensor: (times, positions, continuous quaternions) of its valid samples, or
        # the held (position, orientation) when there are fewer than two.
        self._sensors: list[tuple] = []
        for s in range(positions.shape[1]):
            good = valid[:, s]
            if good.sum() < 2:  # nothing to interpolate from: hold what there is
                held_pos = positions[good][0, s] if good.any() else 0.0
                held_rot = orientations[good][0, s] if good.any() else quat.IDENTITY
                self._sensors.append((None, held_pos, held_rot))
                continue
            if good.all():  # views, not copies (the usual sensor)
                t, p, q = times_s, positions[:, s], orientations[:, s]
            else:
                t, p, q = times_s[good], positions[good, s], orientations[good, s]
            self._sensors.append((t, p, continuous_quaternions(q)))
        self._times = times_s
        self._extra = None if extra is None else pick(extra)

    def __len__(self) -> int:
        return len(self.grid)

    def block(
        self, start: int = 0, stop: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(positions (G, S, 3), orientations (G, S, 4), extra (G, K) or None) for
        ``grid[start:stop]``."""
        grid = self.grid[start:stop]
        n_sensors = len(self._sensors)
        out_pos = np.empty((len(grid), n_sensors, 3))
        out_rot = np.empty((len(grid), n_sensors, 4))
        for s, (t, p, q) in enumerate(self._sensors):
            if t is None:
                out_pos[:, s] = p
                out_rot[:, s] = q
                continue
            out_pos[:, s] = _interp_columns(grid, t, p)
            out_rot[:, s] = quat.normalise(_interp_columns(grid, t, q))
        out_extra = None
        if self._extra is not None:
            out_extra = _interp_columns(grid, self._times, self._extra)
        return out_pos, out_rot, out_extra


def resample(
    times_s: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray,
    valid: np.ndarray,
    fps: float,
    *,
    extra: np.ndarray | None = None,
    names=(),
    gap_threshold_s: float | None = None,
    at_times_s: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, ResampleReport]:
    """Resample sensor frames onto ``fps`` (or onto the capture times ``at_times_s``).

    ``times_s`` (F,) capture times in seconds (any origin, increasing after sorting);
    ``positions`` (F, S, 3) metres; ``orientations`` (F, S, 4) (w, x, y, z); ``valid``
    (F, S) bool; ``extra`` (F, K) other scalar channels (strain, camera values).
    Invalid samples are ignored per sensor and bridged by interpolation.
    Returns (grid_s (G,), positions (G, S, 3), orientations (G, S, 4), extra (G, K) or
    None, report); ``grid_s`` starts at 0 (the first capture). With ``at_times_s`` (G,)
    seconds on the same clock as ``times_s`` (e.g. the capture times a live session showed),
    the grid is those times instead, measured from the first capture the same way.
    Block by block: :class:`Resampler`.
    """
    resampler = Resampler(
        times_s,
        positions,
        orientations,
        valid,
        fps,
        extra=extra,
        names=names,
        gap_threshold_s=gap_threshold_s,
        at_times_s=at_times_s,
    )
    return (resampler.grid, *resampler.block(), resampler.report)
