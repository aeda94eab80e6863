"""Feet and floor: contact detection, planting without slide, smooth release, no sinking.

A performer's foot is *planted* while its ankle is within ``contact_height`` of its
standing height and moves slower than ``contact_speed`` horizontally. While planted, the
character's foot keeps the horizontal place where it was planted (no slide); on release
the difference to the free target fades out over ``release_s`` (a smoothstep), so there
is no jump. Vectorised over frames; state carries across calls so a live stream and a
whole take give the same result. Metres, seconds; Blender axes, floor Z = 0.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from ...common import rotation_arrays as quat
from ...common import rotation_floats as rot
from . import scalar


@dataclass(frozen=True)
class FloorOptions:
    """Floor and planting settings (metres, m/s, seconds)."""

    contact_height: float = 0.03  # performer ankle this close to standing height: on floor
    contact_speed: float = 0.35  # and slower than this horizontally
    release_s: float = 0.2
    flat_band: float = 0.04  # character ankle lift over which the foot goes from flat to free
    floor_band: float = 0.12  # lift over which height goes from floor-referenced to table
    # The performer-side thresholds (contact_height, contact_speed) hold for a performer
    # of this stature (metres) and scale with theirs; None: they are absolute.
    reference_height: float | None = 1.70

    def for_performer(self, height: float) -> FloorOptions:
        """These options with the performer-side thresholds in metres for a performer of
        stature ``height`` (m); absolute options are returned as they are."""
        if self.reference_height is None:
            return self
        k = float(height) / self.reference_height
        return replace(
            self,
            contact_height=self.contact_height * k,
            contact_speed=self.contact_speed * k,
            reference_height=None,
        )


class FootPlanter:
    """Locks the horizontal position of planted feet; handles (N, F) feet at once."""

    def __init__(self, feet: int = 2, release_s: float = 0.2) -> None:
        self.feet = feet
        self.release_s = release_s
        self.reset()

    def reset(self) -> None:
        f = self.feet
        self.contact = np.zeros(f, bool)
        self.lock_xy = np.zeros((f, 2))
        self.release_offset = np.zeros((f, 2))
        self.release_time = np.full(f, -np.inf)
        self.last_time = -np.inf

    def __call__(self, free_xy: np.ndarray, contact: np.ndarray, times_s: np.ndarray):
        """Planted-foot positions (N, F, 2) from free targets (N, F, 2) and contact flags
        (N, F) at ``times_s`` (N,) seconds.

        Vectorised within each run of contact or release; a Python step per run (a few a
        second), because each lock starts where the previous release left the foot."""
        n = len(times_s)
        out = np.array(free_xy, dtype=float, copy=True)
        for f in range(self.feet):
            flags = contact[:, f]
            before = np.concatenate(([self.contact[f]], flags[:-1]))
            bounds = [0, *np.flatnonzero(flags != before).tolist(), n]
            for a, b in itertools.pairwise(bounds):
                if a == b:
                    continue
                changed = flags[a] != (self.contact[f] if a == 0 else flags[a - 1])
                if flags[a]:
                    if changed:
                        # Lock where the foot is now, release fade included: no jump.
                        fade = self._fade(times_s[a] - self.release_time[f])
                        self.lock_xy[f] = free_xy[a, f] + self.release_offset[f] * fade
                    out[a:b, f] = self.lock_xy[f]
                else:
                    if changed:
                        self.release_offset[f] = self.lock_xy[f] - free_xy[a, f]
                        self.release_time[f] = times_s[a]
                    fade = self._fade(times_s[a:b] - self.release_time[f])
                    out[a:b, f] = (
                        free_xy[a:b, f] + self.release_offset[f] * np.asarray(fade)[..., None]
                    )
            self.contact[f] = flags[-1]
        self.last_time = float(times_s[-1])
        return out

    def step(self, free_xy: list[list[float]], contact: list[bool], time_s: float):
        """Float twin of :meth:`__call__` for one frame: ``free_xy`` (F lists of 2,
        metres), ``contact`` (F bools); returns the planted positions (F lists of 2).
        Same state and rule; the live solver's fast path (no numpy call per foot)."""
        out = []
        for f in range(self.feet):
            flag = bool(contact[f])
            changed = flag != bool(self.contact[f])
            free = free_xy[f]
            if flag:
                if changed:
                    # Lock where the foot is now, release fade included: no jump.
                    fade = self._fade_one(time_s - float(self.release_time[f]))
                    offset = self.release_offset[f].tolist()
                    self.lock_xy[f] = [free[0] + offset[0] * fade, free[1] + offset[1] * fade]
                out.append(self.lock_xy[f].tolist())
            else:
                if changed:
                    lock = self.lock_xy[f].tolist()
                    self.release_offset[f] = [lock[0] - free[0], lock[1] - free[1]]
                    self.release_time[f] = time_s
                fade = self._fade_one(time_s - float(self.release_time[f]))
                offset = self.release_offset[f].tolist()
                out.append([free[0] + offset[0] * fade, free[1] + offset[1] * fade])
            self.contact[f] = flag
        self.last_time = float(time_s)
        return out

    def _fade_one(self, since: float) -> float:
        """Float twin of :meth:`_fade`: one time (seconds) on floats."""
        return 1.0 - scalar.smoothstep(since / max(self.release_s, 1e-6))

    def _fade(self, since):
        return 1.0 - smoothstep(np.asarray(since, dtype=float) / max(self.release_s, 1e-6))


def smoothstep(x: np.ndarray) -> np.ndarray:
    """``3x^2 - 2x^3`` of ``x`` clipped to [0, 1] (the floor's and the contacts' blend);
    :func:`.scalar.smoothstep` is its float twin."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def flatten_on_floor(foot_orientations: np.ndarray, lift: np.ndarray, band: float) -> np.ndarray:
    """Foot orientations (..., 4) blended towards their heading alone (flat on the floor)
    as the ankle ``lift`` (...,) above standing height (metres) goes to zero."""
    weight = 1.0 - smoothstep(np.maximum(lift, 0.0) / band)
    return quat.slerp(foot_orientations, quat.yaw_only(foot_orientations), weight)


def flatten_on_floor_one(foot_orientations, lift, band: float) -> list[tuple]:
    """Float twin of :func:`flatten_on_floor` for one frame: ``foot_orientations`` F
    quaternions (w, x, y, z), ``lift`` F floats (metres); F quaternions."""
    return [
        rot.quat_slerp(q, rot.quat_yaw_only(q), 1.0 - scalar.smoothstep(max(up, 0.0) / band))
        for q, up in zip(foot_orientations, lift, strict=True)
    ]


def keep_above_floor(
    ankles: np.ndarray, foot_orientations: np.ndarray, foot_points: np.ndarray
) -> np.ndarray:
    """Ankle positions (..., F, 3) lifted so that no foot point (heel, sole, toe given as
    (F, P, 3) offsets from the ankle in the rest frame) is below Z = 0."""
    rotated = quat.rotate(foot_orientations[..., None, :], foot_points)
    lowest = np.min(ankles[..., None, 2] + rotated[..., 2], axis=-1)
    lifted = ankles.copy()
    lifted[..., 2] += np.maximum(0.0, -lowest)
    return lifted


def keep_above_floor_one(ankles, foot_orientations, foot_points) -> list[tuple]:
    """Float twin of :func:`keep_above_floor` for one frame: ``ankles`` F points (metres),
    ``foot_orientations`` F quaternions (w, x, y, z), ``foot_points`` F sequences of
    offsets from the ankle (rest frame); the F lifted ankles."""
    lifted = []
    for (x, y, z), q, points in zip(ankles, foot_orientations, foot_points, strict=True):
        lowest = min(z + rot.quat_rotate(q, point)[2] for point in points)
        lifted.append((x, y, z + max(0.0, -lowest)))
    return lifted
