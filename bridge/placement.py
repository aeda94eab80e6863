"""Where a tracker's transmitter sits in the studio: device frame -> studio frame.

A reading from a magnetic tracker is relative to its transmitter. The studio frame is
Blender's: right-handed, Z up, metres, the performer initially facing -Y. A placement is
the transmitter's position in the studio (metres) and the rotation (w, x, y, z) taking
transmitter-frame vectors into the studio frame, so that

    studio_position    = position + rotate(orientation, device_position)
    studio_orientation = orientation * device_orientation
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..common import plausibility
from ..common.rotation_floats import (
    Quaternion,
    Vector,
    quat_conjugate,
    quat_has_direction,
    quat_multiply,
    quat_normalise,
    quat_positive_w,
    quat_rotate,
)

# Polhemus and Ascension transmitters report X forward, Y right, Z down. Mounted upright
# (Z down towards the floor) a half turn about X brings Z up; 1 m above the floor keeps a
# standing performer inside a 72-inch Flock's full scale. Configurable per device.
DEFAULT_TRANSMITTER_POSITION: Vector = (0.0, 0.0, 1.0)
DEFAULT_TRANSMITTER_ORIENTATION: Quaternion = (0.0, 1.0, 0.0, 0.0)
MAX_TRANSMITTER_DISTANCE_M = plausibility.TRANSMITTER_PLACEMENT_LIMIT_M
"""How far from the studio origin a transmitter may sit (m, 50: the shared limit of
``common/plausibility.py``): a large stage, not 1e6 m (every frame that far away) or
1e39 m (beyond float32: frames the wire cannot carry)."""


@dataclass(frozen=True)
class Placement:
    position: Vector = DEFAULT_TRANSMITTER_POSITION
    orientation: Quaternion = DEFAULT_TRANSMITTER_ORIENTATION

    def __post_init__(self) -> None:
        if not (
            len(self.position) == 3
            and all(math.isfinite(v) for v in self.position)
            and math.hypot(*self.position) <= MAX_TRANSMITTER_DISTANCE_M
        ):
            raise ValueError(
                f"transmitter position {tuple(self.position)} is not within "
                f"{MAX_TRANSMITTER_DISTANCE_M:g} m of the studio origin: expected [x, y, z] in m"
            )
        if not quat_has_direction(self.orientation):
            raise ValueError(
                f"transmitter orientation {self.orientation} has no direction: expected a "
                "non-zero quaternion [w, x, y, z]"
            )
        orientation = quat_positive_w(quat_normalise(self.orientation))
        object.__setattr__(self, "orientation", orientation)

    def to_studio(
        self, position: Vector | None, orientation: Quaternion | None
    ) -> tuple[Vector | None, Quaternion | None]:
        """Device-frame reading (metres, (w, x, y, z)) -> studio frame."""
        studio_position = None
        if position is not None:
            r = quat_rotate(self.orientation, position)
            t = self.position
            studio_position = (t[0] + r[0], t[1] + r[1], t[2] + r[2])
        studio_orientation = None
        if orientation is not None:
            studio_orientation = quat_multiply(self.orientation, orientation)
        return studio_position, studio_orientation

    def to_device(self, position: Vector, orientation: Quaternion) -> tuple[Vector, Quaternion]:
        """Studio frame -> device frame (what an emulated tracker reports)."""
        inverse = quat_conjugate(self.orientation)
        t = self.position
        local = quat_rotate(inverse, (position[0] - t[0], position[1] - t[1], position[2] - t[2]))
        return local, quat_multiply(inverse, orientation)


IDENTITY_PLACEMENT = Placement((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))


def parse_triple(text: str) -> tuple[float, ...]:
    """``"x,y,z"`` or ``"x,y,z,w,qx,qy,qz"`` from a command line (metres, (w, x, y, z))."""
    return tuple(float(part) for part in text.split(","))
