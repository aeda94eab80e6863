"""The One Euro filter (Casiez, Roussel and Vogel, CHI 2012) for sensor jitter.

A first-order low-pass whose cutoff rises with speed: slow motion (a held pose) is
smoothed hard, fast motion passes with little lag. Parameters, all exposed:

- ``min_cutoff_hz``: cutoff at rest (lower = less jitter, more lag when slow);
- ``beta``: cutoff increase per unit of speed (s/m for positions); higher = less lag
  on fast motion;
- ``derivative_cutoff_hz``: cutoff of the speed estimate itself.

Warm start: until the filter has seen as many samples as its smoothing window, its
estimate is at least the running mean of all samples so far (the weight of a new sample
is never below 1/count), so the noise of the very first sample does not linger.

The speed is the norm over the last axis (a 3-D point moves as one, so its three
coordinates share one cutoff). State is kept between calls, so a live stream filtered
frame by frame gives the same result as the whole take filtered at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OneEuroParams:
    """One Euro parameters (Hz, Hz per unit/s, Hz)."""

    min_cutoff_hz: float = 1.0
    beta: float = 4.0
    derivative_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        if not (self.min_cutoff_hz > 0 and self.derivative_cutoff_hz > 0 and self.beta >= 0):
            raise ValueError(
                "One Euro parameters: min_cutoff_hz and derivative_cutoff_hz must be positive "
                f"Hz and beta >= 0, got {self}"
            )


class OneEuroFilter:
    """A One Euro filter over arrays of shape (N, ..., D), filtered along axis 0.

    One state, kept as Python floats (the filtered value and speed of each group of D
    values, the last time and the sample count): :meth:`__call__` filters a batch,
    :meth:`step` one frame, both through the same recursion (:func:`_step_groups`), so a
    stream may mix them. A batch whose frame shape differs from the state's starts over."""

    def __init__(self, params: OneEuroParams | None = None) -> None:
        self.params = params or OneEuroParams()
        self.reset()

    def reset(self) -> None:
        self.value: list[list[float]] | None = None  # G groups of D filtered values
        self.speed: list[float] | None = None  # G speeds (units per second)
        self.shape: tuple[int, ...] | None = None  # one frame's array shape
        self.time: float | None = None  # seconds
        self.count = 0

    def __call__(self, values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
        """Filtered copy of ``values`` (N, ..., D) sampled at ``times_s`` (N,) seconds."""
        values = np.asarray(values, dtype=float)
        times = np.asarray(times_s, dtype=float)
        n = len(values)
        if n == 0:
            return np.empty_like(values)
        shape = values.shape[1:]
        rows = []
        start = 0
        if self.value is None or self.shape != shape:
            first = self.step(values[0].reshape(-1, shape[-1]).tolist(), float(times[0]), shape)
            rows.append([c for group in first for c in group])
            start = 1
        if start < n:
            # Everything that depends only on the time steps, for all frames at once; the
            # recursion itself is the one :meth:`step` runs.
            p = self.params
            previous = np.concatenate(([self.time], times[start:-1]))
            dt = times[start:] - previous
            dt = np.where(dt > 1e-6, dt, 1.0 / 60.0)  # repeated stamps: the usual rate
            speed_alpha = 1.0 / (1.0 + 1.0 / (2.0 * math.pi * p.derivative_cutoff_hz * dt))
            cutoff_scale = 2.0 * math.pi * dt
            floor = 1.0 / (self.count + 1.0 + np.arange(n - start))
            steps = zip(
                values[start:].reshape(n - start, -1).tolist(),
                dt.tolist(),
                speed_alpha.tolist(),
                cutoff_scale.tolist(),
                floor.tolist(),
                strict=True,
            )
            if shape[-1] == 3:
                rows += _points(steps, self.value, self.speed, p.min_cutoff_hz, p.beta)
            elif shape == (4,):
                rows += _quaternion(steps, self.value, self.speed, p.min_cutoff_hz, p.beta)
            else:
                value, speed, size = self.value, self.speed, shape[-1]
                for flat, dt_i, alpha_i, scale_i, floor_i in steps:
                    frame = [flat[k : k + size] for k in range(0, len(flat), size)]
                    _step_groups(
                        frame,
                        value,
                        speed,
                        dt_i,
                        alpha_i,
                        scale_i,
                        floor_i,
                        p.min_cutoff_hz,
                        p.beta,
                    )
                    rows.append([c for group in value for c in group])
            self.time = float(times[-1])
            self.count += n - start
        return np.array(rows, dtype=float).reshape(values.shape)

    def step(self, frame: list[list[float]], time_s: float, shape: tuple[int, ...]):
        """Float twin of :meth:`__call__` for one frame given as Python floats, ``frame`` (G
        groups of D values, e.g. 6 points of 3 coordinates), ``shape`` the array shape of
        one frame ((6, 3), or (4,) for one quaternion); the same state. Returns the
        filtered groups (G lists of D)."""
        p = self.params
        if self.value is None or self.shape != tuple(shape):
            self.value = [list(g) for g in frame]
            self.speed = [0.0] * len(frame)
            self.shape = tuple(shape)
            self.time = float(time_s)
            self.count += 1
            return [list(g) for g in frame]
        dt = time_s - self.time
        if not dt > 1e-6:
            dt = 1.0 / 60.0  # repeated stamps: assume the usual rate
        speed_alpha = 1.0 / (1.0 + 1.0 / (2.0 * math.pi * p.derivative_cutoff_hz * dt))
        cutoff_scale = 2.0 * math.pi * dt
        floor = 1.0 / (self.count + 1.0)  # warm start: at least the running mean
        _step_groups(
            frame,
            self.value,
            self.speed,
            dt,
            speed_alpha,
            cutoff_scale,
            floor,
            p.min_cutoff_hz,
            p.beta,
        )
        self.time = float(time_s)
        self.count += 1
        return list(self.value)


def _step_groups(frame, current, speeds, dt, speed_alpha, cutoff_scale, floor, min_cutoff, beta):
    """One One Euro step for each group (a point, a quaternion) on Python floats, updating
    ``current`` (filtered values, G lists of D) and ``speeds`` (G) in place. The speed is
    the Euclidean norm of the group's step over ``dt`` seconds."""
    hypot = math.hypot
    for g, x in enumerate(frame):
        v = current[g]
        if len(v) == 3:  # a point: unrolled, the batch path's commonest group
            d0, d1, d2 = x[0] - v[0], x[1] - v[1], x[2] - v[2]
            speed = speeds[g] + (hypot(d0, d1, d2) / dt - speeds[g]) * speed_alpha
        else:
            step = [a - b for a, b in zip(x, v, strict=True)]
            speed = speeds[g] + (hypot(*step) / dt - speeds[g]) * speed_alpha
        speeds[g] = speed
        alpha = 1.0 / (1.0 + 1.0 / (cutoff_scale * (min_cutoff + beta * speed)))
        if alpha < floor:
            alpha = floor
        if len(v) == 3:
            current[g] = [v[0] + alpha * d0, v[1] + alpha * d1, v[2] + alpha * d2]
        else:
            current[g] = [b + alpha * d for b, d in zip(v, step, strict=True)]


def _points(steps, current, speeds, min_cutoff, beta) -> list[list[float]]:
    """:func:`_step_groups` over many frames of 3-D points (the batch path's filter),
    inlined: ``steps`` yields (frame as a flat list of G * 3 floats, dt, speed alpha,
    cutoff scale, floor); ``current`` (G lists of 3) and ``speeds`` (G) are updated in
    place. Returns each frame's filtered values, flat. The same arithmetic, in the same
    order, as :func:`_step_groups`."""
    hypot = math.hypot
    flat = [c for v in current for c in v]
    speed = list(speeds)
    groups = range(len(speed))
    rows = []
    for x, dt, speed_alpha, cutoff_scale, floor in steps:
        for g in groups:
            k = 3 * g
            v0, v1, v2 = flat[k], flat[k + 1], flat[k + 2]
            d0, d1, d2 = x[k] - v0, x[k + 1] - v1, x[k + 2] - v2
            s = speed[g]
            s = s + (hypot(d0, d1, d2) / dt - s) * speed_alpha
            speed[g] = s
            alpha = 1.0 / (1.0 + 1.0 / (cutoff_scale * (min_cutoff + beta * s)))
            if alpha < floor:
                alpha = floor
            flat[k], flat[k + 1], flat[k + 2] = v0 + alpha * d0, v1 + alpha * d1, v2 + alpha * d2
        rows.append(flat[:])
    current[:] = [flat[k : k + 3] for k in range(0, len(flat), 3)]
    speeds[:] = speed
    return rows


def _quaternion(steps, current, speeds, min_cutoff, beta) -> list[list[float]]:
    """:func:`_step_groups` over many frames of one group of 4 (a quaternion, the chest
    twist), inlined as :func:`_points` is; the same arithmetic, in the same order."""
    hypot = math.hypot
    v0, v1, v2, v3 = current[0]
    s = speeds[0]
    rows = []
    for x, dt, speed_alpha, cutoff_scale, floor in steps:
        d0, d1, d2, d3 = x[0] - v0, x[1] - v1, x[2] - v2, x[3] - v3
        s = s + (hypot(d0, d1, d2, d3) / dt - s) * speed_alpha
        alpha = 1.0 / (1.0 + 1.0 / (cutoff_scale * (min_cutoff + beta * s)))
        if alpha < floor:
            alpha = floor
        v0, v1, v2, v3 = v0 + alpha * d0, v1 + alpha * d1, v2 + alpha * d2, v3 + alpha * d3
        rows.append([v0, v1, v2, v3])
    current[0] = [v0, v1, v2, v3]
    speeds[0] = s
    return rows
