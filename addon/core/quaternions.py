"""Rotation utilities on numpy arrays for the core: quaternions (w, x, y, z), unit
length, vectorised over any leading axes (see :mod:`bridge.quaternions` for the
conventions).

One implementation serves both programs: the bridge must run without the add-on, but
the add-on ships the bridge, so this module re-exports the bridge's instead of keeping a
copy that could drift.
"""

from ...bridge.quaternions import *  # noqa: F403
from ...bridge.quaternions import __all__  # noqa: F401
