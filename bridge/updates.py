"""What a reader hands the running bridge: typed updates, one loop applies them.

A reader turns its device's records (:mod:`bridge.samples`) into these, in wire order;
:meth:`bridge.runtime.DeviceRunner.deliver` applies each to the assembler and makes a
frame at every :class:`CycleEnd` when the device is the studio's clock. A reader class
declares the update types it yields in ``yields``; the bridge reads that to know what a
device carries (points, strain, a camera) and nothing else about it.
"""

from __future__ import annotations

from typing import NamedTuple

from ..common import wire
from ..common.rotation_floats import Quaternion, Vector


class PointUpdate(NamedTuple):
    """One sensor's pose, by the key the studio config maps to a body point (a station
    number as text, a VMC tracker serial, a humanoid bone name).

    ``position`` in metres, ``orientation`` (w, x, y, z), either None when not reported.
    ``in_transmitter_frame``: True when the pose is in the device's transmitter frame (the
    device's placement turns it into studio frame), False when already in studio frame.
    ``status`` is a wire status (``wire.STATUS_OK``, ``wire.STATUS_WARNING``).
    """

    key: str
    position: Vector | None
    orientation: Quaternion | None
    status: int
    in_transmitter_frame: bool


class BodyUpdate(NamedTuple):
    """Every body point at once (a virtual performer), studio frame: ``positions``
    (POINT_COUNT, 3) in metres, ``orientations`` (POINT_COUNT, 4) as (w, x, y, z),
    ``valid`` (POINT_COUNT,) booleans."""

    positions: object
    orientations: object
    valid: object


class StrainUpdate(NamedTuple):
    """Bend values in [0, 1], in the device's channel order (the config's ``strain``
    list maps each channel to a strain slot)."""

    values: object


class CameraUpdate(NamedTuple):
    """One camera reading, as it goes on the wire."""

    state: wire.CameraState


class PerformanceTime(NamedTuple):
    """The updates that follow were captured at ``time_s`` seconds on the performance's
    own clock (a virtual source running faster than real time stamps its own frames)."""

    time_s: float


class CycleEnd(NamedTuple):
    """The device completed one output cycle: a frame is due if it is the clock."""


CYCLE_END = CycleEnd()
