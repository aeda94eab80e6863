"""A simulated camera operator for FreeD: ``sim://camera?seed=N&speed=X&id=I``.

The operator follows the action the way a broadcast camera does: slow pans with an eased
start and stop, a little tilt, an occasional push-in (zoom) and the focus pulled with it.
Everything is a deterministic function of time and seed, so an emulator and a test can
both compute the same reading. Units follow FreeD: degrees (pan from +Y, positive
clockwise seen from above; tilt positive up), metres, raw 24-bit-range encoder counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.urls import DeviceUrl, UrlError
from .samples import CameraRecord

URL_FORM = "sim://camera?seed=N&speed=1|max&rate=HZ&id=I&tilt=DEG&pan=DEG&zoom_min=N&zoom_max=N"

DEFAULT_TILT_DEG = -3.0
"""Centre tilt (degrees, positive up): the lens 1.5 m high looks a little down."""
TILT_SWING_DEG = 2.0
"""The operator's tilt wanders this far either side of the centre tilt."""

# Panasonic-style encoder range (PROTOCOLS.md): 0x555..0xFFF for zoom and focus.
DEFAULT_ZOOM_RANGE = (0x555, 0xFFF)


@dataclass
class CameraSamples:
    """Camera readings at N times: degrees, metres (N, 3), raw counts."""

    times_s: np.ndarray
    pan: np.ndarray
    tilt: np.ndarray
    roll: np.ndarray
    position: np.ndarray
    zoom: np.ndarray
    focus: np.ndarray

    def record(self, index: int, camera_id: int) -> CameraRecord:
        return CameraRecord(
            camera_id,
            float(self.pan[index]),
            float(self.tilt[index]),
            float(self.roll[index]),
            tuple(float(v) for v in self.position[index]),
            int(self.zoom[index]),
            int(self.focus[index]),
            0,
        )


class CameraOperator:
    """A pedestal camera 4 m in front of the performer (at Y = -4 m, lens 1.5 m high),
    looking towards +Y (pan 0) and following them.

    ``tilt_deg``: the centre tilt, which the operator wanders ``TILT_SWING_DEG`` either
    side of. ``pan_deg``: the widest pan either side of +Y (None: the seed's own swing, two
    sines of 4-12 degrees each, up to 24 degrees). ``zoom_range``: the raw counts the
    operator zooms between (all the way out at the first, all the way in at the second);
    the lens maps counts to focal length through its own calibration, so a narrower range
    here is a shorter push-in, not a different lens."""

    def __init__(
        self,
        seed: int = 1,
        *,
        rate_hz: float = 50.0,
        realtime: bool = True,
        camera_id: int = 1,
        zoom_range: tuple[int, int] = DEFAULT_ZOOM_RANGE,
        tilt_deg: float = DEFAULT_TILT_DEG,
        pan_deg: float | None = None,
    ) -> None:
        rng = np.random.default_rng(seed)
        self.rate_hz = rate_hz
        self.realtime = realtime
        self.duration_s = None
        self.camera_id = camera_id
        self.zoom_range = zoom_range
        # Incommensurate periods so that the motion never visibly repeats.
        self._pan_periods = rng.uniform(9.0, 17.0, 2)
        self._pan_amplitudes = rng.uniform(4.0, 12.0, 2)
        if pan_deg is not None:  # the same motion, scaled so its widest swing is pan_deg
            self._pan_amplitudes *= pan_deg / self._pan_amplitudes.sum()
        self.tilt_deg = tilt_deg
        self._phases = rng.uniform(0.0, 2 * np.pi, 5)
        self._zoom_period = rng.uniform(12.0, 20.0)

    def sample(self, times_s) -> CameraSamples:
        t = np.atleast_1d(np.asarray(times_s, dtype=float))
        p = self._phases
        pan = np.zeros_like(t)
        for i in range(2):
            pan += self._pan_amplitudes[i] * np.sin(2 * np.pi * t / self._pan_periods[i] + p[i])
        tilt = self.tilt_deg + TILT_SWING_DEG * np.sin(2 * np.pi * t / 11.0 + p[2])
        roll = 0.1 * np.sin(2 * np.pi * t / 7.0 + p[3])
        position = np.stack(
            [0.02 * np.sin(2 * np.pi * t / 13.0), np.full_like(t, -4.0), np.full_like(t, 1.5)],
            axis=-1,
        )
        low, high = self.zoom_range
        # Eased push-in and pull-out: smoothstep of a slow triangle wave.
        phase = (t / self._zoom_period + p[4] / (2 * np.pi)) % 1.0
        triangle = 1.0 - np.abs(2.0 * phase - 1.0)
        eased = triangle * triangle * (3.0 - 2.0 * triangle)
        zoom = np.round(low + (high - low) * eased).astype(np.int64)
        # Focus follows the subject distance, which the push-in does not change much.
        focus = np.round(low + (high - low) * (0.4 + 0.1 * np.sin(2 * np.pi * t / 9.0))).astype(
            np.int64
        )
        return CameraSamples(t, pan, tilt, roll, position, zoom, focus)

    def calibration(self) -> dict:
        return {"kind": "camera", "zoom_range": list(self.zoom_range), "camera_id": self.camera_id}


def open_camera(url: DeviceUrl) -> CameraOperator:
    url.check_known(
        {"seed", "speed", "rate", "id", "tilt", "pan", "zoom_min", "zoom_max"}, URL_FORM
    )
    speed = url.get("speed", "1")
    if speed not in ("1", "max"):
        raise UrlError(f"{url.text}: speed={speed!r}; the camera plays at 1 or max ({URL_FORM})")
    pan = url.number("pan", 0.0, URL_FORM, low=0, high=90) if "pan" in url.params else None
    zoom_range = (
        url.integer("zoom_min", DEFAULT_ZOOM_RANGE[0], URL_FORM, low=0, high=0xFFFFFF),
        url.integer("zoom_max", DEFAULT_ZOOM_RANGE[1], URL_FORM, low=1, high=0xFFFFFF),
    )
    if zoom_range[1] < zoom_range[0]:
        raise UrlError(f"{url.text}: zoom_max is below zoom_min ({URL_FORM})")
    return CameraOperator(
        url.integer("seed", 1, URL_FORM),
        rate_hz=url.number("rate", 50.0, URL_FORM, low=1, high=1000),
        realtime=speed != "max",
        camera_id=url.integer("id", 1, URL_FORM, low=0, high=255),
        zoom_range=zoom_range,
        tilt_deg=url.number("tilt", DEFAULT_TILT_DEG, URL_FORM, low=-90, high=90),
        pan_deg=pan,
    )
