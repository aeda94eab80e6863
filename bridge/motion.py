"""What drives an emulator or a virtual source: ``sim://...`` and ``bvh://...`` URLs.

``sim://camera?...`` is the simulated camera operator (:mod:`bridge.camera_sim`); every
other ``sim://`` motion and every ``bvh://`` file is a performer from
:mod:`bridge.performers`.
"""

from __future__ import annotations

from ..common import urls
from .camera_sim import CameraOperator, open_camera

MOTION_FORM = (
    "sim://MOTION?height=H&seed=N&speed=X, sim://camera?seed=N, bvh://FILE?scale=S&speed=X"
)


def open_motion(text: str):
    """A performer (``sample(times)`` -> SensorSamples) or a :class:`CameraOperator`."""
    url = urls.parse(text, MOTION_FORM)
    if url.scheme == "sim" and url.target == "camera":
        return open_camera(url)
    if url.scheme not in ("sim", "bvh"):
        raise urls.UrlError(
            f"{text}: scheme {url.scheme!r} is not a motion (expected {MOTION_FORM})"
        )
    from .performers import open_performer

    return open_performer(text)


def is_camera(motion) -> bool:
    return isinstance(motion, CameraOperator)
