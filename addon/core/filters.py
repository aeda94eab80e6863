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

_SCALAR_LIMIT = 8  # channels up to which the per-frame loop runs on Python floats (faster)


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
    """A One Euro filter over arrays of shape (N, ..., D), filtered along axis 0."""

    def __init__(self, params: OneEuroParams | None = None) -> None:
        self.params = params or OneEuroParams()
        self.reset()

    def reset(self) -> None:
        self._value: np.ndarray | None = None
        self._speed: np.ndarray | None = None
        self._time: float | None = None
        self._count = 0
        # While a live stream runs, :meth:`step` keeps the state as Python floats (filtered
        # values, speeds, frame shape) instead of converting it to arrays every frame;
        # :meth:`_sync_arrays` turns it back into ``_value`` / ``_speed`` when needed.
        self._floats: tuple[list, list, tuple[int, ...]] | None = None

    def _sync_arrays(self) -> None:
        """Bring ``_value`` and ``_speed`` up to date after :meth:`step` calls."""
        if self._floats is not None:
            current, speeds, shape = self._floats
            self._value = np.array(current, dtype=float).reshape(shape)
            self._speed = np.array(speeds, dtype=float).reshape((*shape[:-1], 1))
            self._floats = None

    def __call__(self, values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
        """Filtered copy of ``values`` (N, ..., D) sampled at ``times_s`` (N,) seconds."""
        values = np.asarray(values, dtype=float)
        times = np.asarray(times_s, dtype=float)
        out = np.empty_like(values)
        p = self.params
        self._sync_arrays()
        value, speed, last_t = self._value, self._speed, self._time
        count = self._count
        n = len(values)
        if n == 0:
            return out
        # Everything that depends only on the time steps is computed for all frames at once;
        # alpha = 1 / (1 + tau / dt), tau = 1 / (2 pi cutoff).
        previous = np.concatenate(([times[0] if last_t is None else last_t], times[:-1]))
        dt = times - previous
        dt = np.where(dt > 1e-6, dt, 1.0 / 60.0)  # repeated stamps: assume the usual rate
        speed_alpha = 1.0 / (1.0 + 1.0 / (2.0 * np.pi * p.derivative_cutoff_hz * dt))
        cutoff_scale = 2.0 * np.pi * dt
        floor = 1.0 / (count + 1.0 + np.arange(n))  # warm start: at least the running mean
        start = 0
        if value is None or value.shape != values.shape[1:]:
            value = values[0].copy()
            speed = np.zeros((*values.shape[1:-1], 1))
            out[0] = value
            start = 1
        min_cutoff, beta = p.min_cutoff_hz, p.beta
        if value.size <= _SCALAR_LIMIT:
            value, speed = self._scalar_loop(
                values, out, start, value, speed, dt, speed_alpha, cutoff_scale, floor
            )
        else:
            ones = np.ones((values.shape[-1], 1))
            for i in range(start, n):
                step = values[i] - value
                raw_speed = np.sqrt((step * step) @ ones) / dt[i]
                speed = speed + (raw_speed - speed) * speed_alpha[i]
                alpha = 1.0 / (1.0 + 1.0 / (cutoff_scale[i] * (min_cutoff + beta * speed)))
                value = value + np.maximum(alpha, floor[i]) * step
                out[i] = value
        last_t = float(times[-1])
        count += n
        self._value, self._speed, self._time = value, speed, last_t
        self._count = count
        return out

    def _scalar_loop(self, values, out, start, value, speed, dt, speed_alpha, cutoff_scale, floor):
        """The same recursion on plain floats: for a few channels (a quaternion, a point)
        Python arithmetic beats numpy's per-call cost by an order of magnitude."""
        p = self.params
        shape = value.shape
        width = shape[-1]
        groups = value.size // width
        data = values.reshape(len(values), groups, width).tolist()
        current = value.reshape(groups, width).tolist()
        speeds = speed.reshape(groups).tolist()
        result = out.reshape(len(values), groups, width)
        dts, s_alpha, scale, floors = (
            dt.tolist(),
            speed_alpha.tolist(),
            cutoff_scale.tolist(),
            floor.tolist(),
        )
        rows = []
        for i in range(start, len(data)):
            _step_groups(
                data[i],
                current,
                speeds,
                dts[i],
                s_alpha[i],
                scale[i],
                floors[i],
                p.min_cutoff_hz,
                p.beta,
            )
            rows.append([list(c) for c in current])
        if rows:
            result[start:] = np.array(rows)
        return np.array(current).reshape(shape), np.array(speeds).reshape(speed.shape)

    def step(self, frame: list[list[float]], time_s: float, shape: tuple[int, ...]):
        """Filter one frame given as Python floats, ``frame`` (G groups of D values, e.g. 6
        points of 3 coordinates), ``shape`` the array shape :meth:`__call__` would see for
        one frame ((6, 3), or (4,) for one quaternion). Returns the filtered groups.

        The same state and recursion as :meth:`__call__` with N = 1 (so a stream may mix
        both), without any numpy call on the values: the live solver's fast path."""
        p = self.params
        floats = self._floats
        if floats is not None and floats[2] == shape:
            current, speeds, _shape = floats
        else:
            self._sync_arrays()
            if self._value is None or self._value.shape != shape:
                self._value = np.array(frame, dtype=float).reshape(shape)
                self._speed = np.zeros((*shape[:-1], 1))
                self._time = float(time_s)
                self._count += 1
                return [list(g) for g in frame]
            current = self._value.reshape(-1, shape[-1]).tolist()
            speeds = self._speed.reshape(-1).tolist()
        dt = time_s - self._time
        if not dt > 1e-6:
            dt = 1.0 / 60.0  # repeated stamps: assume the usual rate
        speed_alpha = 1.0 / (1.0 + 1.0 / (2.0 * math.pi * p.derivative_cutoff_hz * dt))
        cutoff_scale = 2.0 * math.pi * dt
        floor = 1.0 / (self._count + 1.0)
        _step_groups(
            frame, current, speeds, dt, speed_alpha, cutoff_scale, floor, p.min_cutoff_hz, p.beta
        )
        self._floats = (current, speeds, shape)
        self._time = float(time_s)
        self._count += 1
        return list(current)


def _step_groups(frame, current, speeds, dt, speed_alpha, cutoff_scale, floor, min_cutoff, beta):
    """One One Euro step for each group (a point, a quaternion) on Python floats, updating
    ``current`` (filtered values, G lists of D) and ``speeds`` (G) in place."""
    for g, x in enumerate(frame):
        v = current[g]
        step = [a - b for a, b in zip(x, v, strict=True)]
        raw = math.sqrt(sum(d * d for d in step)) / dt
        speeds[g] += (raw - speeds[g]) * speed_alpha
        alpha = 1.0 / (1.0 + 1.0 / (cutoff_scale * (min_cutoff + beta * speeds[g])))
        alpha = max(alpha, floor)
        current[g] = [b + alpha * d for b, d in zip(v, step, strict=True)]
