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


def _alpha(cutoff_hz: np.ndarray, dt: float) -> np.ndarray:
    tau = 1.0 / (2.0 * np.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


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

    def __call__(self, values: np.ndarray, times_s: np.ndarray) -> np.ndarray:
        """Filtered copy of ``values`` (N, ..., D) sampled at ``times_s`` (N,) seconds."""
        values = np.asarray(values, dtype=float)
        times = np.asarray(times_s, dtype=float)
        out = np.empty_like(values)
        p = self.params
        value, speed, last_t = self._value, self._speed, self._time
        count = self._count
        for i in range(len(values)):
            count += 1
            x = values[i]
            if value is None or value.shape != x.shape:
                value = x.copy()
                speed = np.zeros((*x.shape[:-1], 1))
                last_t = times[i]
                out[i] = x
                continue
            dt = times[i] - last_t
            if not dt > 1e-6:
                dt = 1.0 / 60.0  # repeated or missing time stamps: assume the usual rate
            raw_speed = np.linalg.norm(x - value, axis=-1, keepdims=True) / dt
            speed = speed + _alpha(p.derivative_cutoff_hz, dt) * (raw_speed - speed)
            alpha = np.maximum(_alpha(p.min_cutoff_hz + p.beta * speed, dt), 1.0 / count)
            value = value + alpha * (x - value)
            last_t = times[i]
            out[i] = value
        self._value, self._speed, self._time = value, speed, last_t
        self._count = count
        return out
