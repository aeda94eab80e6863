"""Performers: sources of the seven attention-point sensors (simulated or from a file).

``open_performer(url)`` picks the source by URL scheme:

- ``sim://<motion>?height=1.70&seed=1&speed=max`` -- a simulated human (:mod:`.sim`);
- ``bvh://path/to/clip.bvh?scale=0.056444&speed=1`` -- a BVH file through virtual
  sensors (:mod:`.bvh`).
"""

from __future__ import annotations

from ...common import urls
from .base import GroundTruth, Performer

URL_FORMS = (
    "sim://<motion>?height=1.70&seed=0&speed=1|max",
    "bvh://path/to/clip.bvh?scale=0.056444&speed=1|max",
)

__all__ = ["GroundTruth", "Performer", "open_performer"]


def open_performer(url: str) -> Performer:
    """A performer from its URL (see the module docstring for the forms)."""
    form = " or ".join(URL_FORMS)
    parsed = urls.parse(url, form)
    if parsed.scheme == "sim":
        from .sim import open_sim

        return open_sim(parsed)
    if parsed.scheme == "bvh":
        from .bvh import open_bvh

        return open_bvh(parsed)
    raise urls.UrlError(f"unknown performer scheme {parsed.scheme!r} in {url!r}: expected {form}")
