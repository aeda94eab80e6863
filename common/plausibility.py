"""What a reading, a frame, a stream and a performer can physically be: the limits both
programs hold everything to.

A value that frames and passes its CRC can still be absurd (a flipped exponent bit makes
1e30 m; a crafted datagram or take says what it likes). The bridge refuses such readings
from its devices (``bridge/samples.py``, in each device's frame, with each device's own
tighter limits); the wire decoder refuses such frames (``common/wire.py``: stage 4 of
:func:`~lucy_live.common.wire.decode_batch`, and :func:`~lucy_live.common.wire.decode`),
so the add-on's receiver, the take reader and ``lucy bake`` share one gate; the sequence
counter (``common/sequence.py``) will not let one datagram's numbers or times capture a
stream; and a performer profile (``addon/core/profile.py``, the bridge's status datagram,
``lucy calibrate``, ``lucy bake --profile``) is held to :data:`PERFORMER_HEIGHT_RANGE_M`
and :data:`SEGMENT_SHARE_RANGES`. Standard library only (this module sits below both
programs; no sibling import but the body vocabulary).
"""

from __future__ import annotations

import math
from typing import Final

from .body import PERFORMER_HEIGHT_RANGE_M

# --------------------------------------------------------------------------------------
# Readings and frames (units: metres, degrees, quaternions (w, x, y, z))

UNIT_TOLERANCE: Final = 0.01
"""The largest ``abs(|q|^2 - 1)`` of an orientation quaternion (w, x, y, z). A device's
quaternion is normalised by the bridge before it goes on the wire (float32 leaves about
1e-7); 0.01 is the devices' own slack (VMC senders get their own, wider one)."""

STRAIN_RANGE: Final = (0.0, 1.0)
"""Raw strain-gauge values (before the performer's open/closed calibration): 0 is the
device's minimum reading, 1 its maximum."""

TRANSMITTER_PLACEMENT_LIMIT_M: Final = 50.0
"""How far from the studio origin a transmitter (or any device's own origin) may be
placed, metres: the largest stages are under 100 m across."""

DEVICE_REACH_M: Final = 50.0
"""The farthest any device reports a reading from its own origin, metres: VMC senders'
50 m (their own world); Polhemus and Ascension trackers reach under 5 m."""

STUDIO_VOLUME_M: Final = TRANSMITTER_PLACEMENT_LIMIT_M + DEVICE_REACH_M
"""The studio working volume: a world-frame (studio-frame) position more than this many
metres from the studio origin cannot come from a placed device within its reach (100 m)."""

CAMERA_RANGE_M: Final = 100.0
"""A tracked camera's position, metres from the tracking origin (FreeD meaning)."""

CAMERA_MAX_ANGLE_DEG: Final = 360.0
"""A camera head's pan and roll, degrees either way (tilt: :data:`CAMERA_MAX_TILT_DEG`)."""

CAMERA_MAX_TILT_DEG: Final = 90.0
"""A camera head's tilt, degrees up or down."""


def position_problem(position, limit_m: float = STUDIO_VOLUME_M) -> str | None:
    """Why a position (3 numbers, metres) is implausible, or None: not finite, or more
    than ``limit_m`` metres from the origin."""
    if not all(math.isfinite(v) for v in position):
        return "is not finite"
    distance = math.hypot(*position)
    if distance > limit_m:
        return f"is {distance:.3g} metres from the studio origin; expected at most {limit_m:g}"
    return None


def quaternion_problem(q, tolerance: float = UNIT_TOLERANCE) -> str | None:
    """Why an orientation (w, x, y, z) is implausible, or None: not finite, or not a unit
    quaternion within ``tolerance`` of ``|q|^2 = 1``."""
    if not all(math.isfinite(v) for v in q):
        return "is not finite"
    norm_squared = sum(v * v for v in q)
    if abs(norm_squared - 1.0) > tolerance:
        return (
            f"has |q|^2 = {norm_squared:.6g}: not a unit quaternion (w, x, y, z) "
            f"(expected within {tolerance:g} of 1)"
        )
    return None


def strain_problem(value: float) -> str | None:
    """Why a raw strain value is implausible, or None (expected in :data:`STRAIN_RANGE`)."""
    low, high = STRAIN_RANGE
    if not math.isfinite(value) or not low <= value <= high:
        return f"is {value!r}; expected {low:g}..{high:g}"
    return None


def camera_problem(pan: float, tilt: float, roll: float, position) -> str | None:
    """Why a camera state (degrees, FreeD meaning; metres) is implausible, or None."""
    for name, value, limit in (
        ("pan", pan, CAMERA_MAX_ANGLE_DEG),
        ("tilt", tilt, CAMERA_MAX_TILT_DEG),
        ("roll", roll, CAMERA_MAX_ANGLE_DEG),
    ):
        if not math.isfinite(value) or abs(value) > limit:
            return f"camera {name} is {value!r} degrees; expected -{limit:g}..{limit:g}"
    problem = position_problem(position, CAMERA_RANGE_M)
    if problem is not None:
        return f"camera position {problem}"
    return None


# --------------------------------------------------------------------------------------
# Streams: what one datagram may change

MAX_SEQUENCE_JUMP: Final = 1 << 16
"""The most sequence numbers a stream may plausibly skip in one step (frames lost in an
outage): over 18 minutes at 60 frames a second. A forward jump beyond it (or beyond the
counter's window, if that is larger) is a suspect: it needs a following frame that
agrees with it before it is believed, and then starts a new stream (nothing counted
lost)."""

MAX_TIME_JUMP_NS: Final = 60 * 10**9
"""The most a frame's capture or send time (ns, the bridge's monotonic clock) may run
ahead of the stream's newest frame's before the frame is a suspect (as above)."""


# --------------------------------------------------------------------------------------
# Performers (metres)

SEGMENT_SHARE_RANGES: Final = {
    # Winter's ratio of stature (upper arm 0.186, forearm 0.146, thigh 0.245, shank 0.246,
    # foot 0.152, ankle 0.039), half to one and a half times it: the virtual performers'
    # limb ratios (0.6..1.4) and a calibration's measurement error fit; units do not.
    "upper_arm": (0.093, 0.279),
    "forearm": (0.073, 0.219),
    "thigh": (0.1225, 0.3675),
    "shank": (0.123, 0.369),
    "foot_length": (0.076, 0.228),
    # The ankle's height is measured from the foot sensor's, which may sit on the shoe.
    "ankle_height": (0.01, 0.12),
}
"""Each profile segment's length as a share of the performer's height (low, high)."""


def profile_size_problem(height, segments) -> str | None:
    """Why a performer's height (m) and segment lengths (name -> m) are implausible, or
    None: the height outside :data:`PERFORMER_HEIGHT_RANGE_M`, a segment outside its
    :data:`SEGMENT_SHARE_RANGES` share of the height. The message names the field
    (``profile.height``, ``profile.segments.NAME``) and the expected range."""
    low, high = PERFORMER_HEIGHT_RANGE_M
    if (
        not isinstance(height, int | float)
        or isinstance(height, bool)
        or not math.isfinite(height)
        or not low <= height <= high
    ):
        return f"profile.height: expected a stature of {low:g}-{high:g} m, got {height!r}"
    if not isinstance(segments, dict):
        return "profile.segments: expected an object of lengths in metres"
    for name, (share_low, share_high) in SEGMENT_SHARE_RANGES.items():
        value = segments.get(name)
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue  # missing or not a number: the profile's own parser says so
        if not math.isfinite(value) or not share_low * height <= value <= share_high * height:
            return (
                f"profile.segments.{name}: expected {share_low * height:.3f}-"
                f"{share_high * height:.3f} m for a {height:g} m performer, got {value!r}"
            )
    return None
