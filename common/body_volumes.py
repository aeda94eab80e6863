"""A character's body as a few solid volumes: what a hand or forearm must not go into.

Each body part (pelvis, ribcage, thigh...) is an elliptic cylinder along its bone's
direction whose two semi-axes follow the part's profile, fitted to its rest mesh: it spans
the mesh along the bone, and at a few stations along it (the mesh cut into slices of equal
vertex count) its semi-axes are a high percentile of that slice's distances from the axis,
so a rib's tip or a spinous process does not inflate it, and a pelvis that flares from a
narrow floor to wide iliac crests is not counted as wide as its crests all the way down.
Between stations the semi-axes change linearly; beyond the first and last they hold.
The retargeting solver keeps the palms out of them (``addon/core/solver``) and the
quality bench measures how deep hands and forearms go in
(``quality/metrics.penetration_depths``); both read the volumes from here.

Frames and units: everything in the character's rest frame (metres, Blender axes, the
character facing -Y). A volume rides its bone: a point is carried into the rest frame by
the inverse of the bone's pose (its rotation relative to rest, (w, x, y, z), about its
head) before it is tested. numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FIT_PERCENTILE = 90.0
"""The percentile of the mesh's extent a volume's ends and semi-axes are taken at."""

PROFILE_STATIONS = 8
"""The most stations a fitted volume's profile has. Chosen on the geometry of Lucy's bone
meshes alone, no motion: against the envelope of her five parts cut in 12 slices (the
widest vertex of each), the walls' RMS error is 1.12 cm with one station (the plain
cylinder), 0.96 with 4, 0.84 with 6, 0.76 with 8 and 0.88 with 10."""

MIN_SLICE_VERTICES = 16
"""The fewest vertices a station's slice holds: a mesh of fewer than twice this many is
one cylinder (a low-poly box stays a box)."""


@dataclass(frozen=True)
class BodyVolume:
    """An elliptic cylinder of the rest frame (metres) with a profile: from ``start`` (3,)
    along the unit ``axis`` (3,) for ``length``; semi-axes ``radii`` (K, 2) along the unit
    rows of ``basis`` (2, 3), both perpendicular to the axis, at the ``stations`` (K,)
    (metres along the axis from ``start``, increasing; they may lie past either end),
    linear between stations and held beyond them. ``radii`` (2,) with the default
    ``stations`` is a plain cylinder. ``bone``: the bone it rides."""

    bone: str
    start: np.ndarray
    axis: np.ndarray
    length: float
    basis: np.ndarray
    radii: np.ndarray
    stations: np.ndarray = field(default_factory=lambda: np.zeros(1))

    def __post_init__(self):
        radii = np.atleast_2d(np.asarray(self.radii, dtype=float))
        stations = np.atleast_1d(np.asarray(self.stations, dtype=float))
        if radii.shape != (len(stations), 2):
            raise ValueError(
                f"body volume of {self.bone!r}: radii {radii.shape} do not match "
                f"{len(stations)} station(s); expected ({len(stations)}, 2)"
            )
        if np.any(np.diff(stations) <= 0.0):
            raise ValueError(f"body volume of {self.bone!r}: stations must increase")
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "stations", stations)

    def _local(self, points: np.ndarray):
        rel = np.asarray(points, dtype=float) - self.start
        across = rel @ self.basis.T
        return rel @ self.axis, across[..., 0], across[..., 1]

    def semi_axes(self, along: np.ndarray) -> np.ndarray:
        """The two semi-axes (..., 2) metres at ``along`` (...,) metres from the start."""
        along = np.asarray(along, dtype=float)
        return np.stack(
            [np.interp(along, self.stations, self.radii[:, k]) for k in (0, 1)], axis=-1
        )

    def depth(self, points: np.ndarray) -> np.ndarray:
        """How deep (...,) metres the rest-frame ``points`` (..., 3) are inside (0 outside):
        the distance to the wall (at the point's station) along the radial direction, or
        to the nearer end where that is nearer."""
        along, a, b = self._local(points)
        radial = np.hypot(a, b)
        wall = self.wall_radius(a, b, along)
        depth = np.minimum(wall - radial, np.minimum(along, self.length - along))
        return np.maximum(depth, 0.0)

    def wall_radius(self, a: np.ndarray, b: np.ndarray, along: np.ndarray) -> np.ndarray:
        """The wall's distance from the axis (metres) in the direction of the offsets
        (``a``, ``b``) along the basis, ``along`` the axis; the smaller semi-axis on the
        axis itself."""
        axes = self.semi_axes(along)
        ra, rb = axes[..., 0], axes[..., 1]
        rho = np.hypot(np.asarray(a) / ra, np.asarray(b) / rb)
        radial = np.hypot(a, b)
        return np.where(rho > 1e-9, radial / np.maximum(rho, 1e-9), np.minimum(ra, rb))

    def push_out(self, points: np.ndarray) -> np.ndarray:
        """``points`` (..., 3) with those inside moved out to the wall (at their station)
        along their radial direction (the ends are open: a hand is never pushed along a
        thigh); points outside are returned as they are. A point on the axis goes out
        along the first basis row."""
        points = np.asarray(points, dtype=float)
        along, a, b = self._local(points)
        inside = (along > 0.0) & (along < self.length)
        radial = np.hypot(a, b)
        wall = self.wall_radius(a, b, along)
        inside &= radial < wall
        if not np.any(inside):
            return points
        on_axis = radial < 1e-9
        ua = np.where(on_axis, 1.0, a / np.maximum(radial, 1e-9))
        ub = np.where(on_axis, 0.0, b / np.maximum(radial, 1e-9))
        wall = np.where(on_axis, self.semi_axes(along)[..., 0], wall)
        shift = (wall - radial)[..., None] * (
            ua[..., None] * self.basis[0] + ub[..., None] * self.basis[1]
        )
        return np.where(inside[..., None], points + shift, points)


def fit_body_volume(
    bone: str, vertices: np.ndarray, head, tail, x_axis, percentile: float = FIT_PERCENTILE
) -> BodyVolume:
    """The volume of a body part from its rest mesh ``vertices`` (V, 3) and its bone's
    rest ``head``, ``tail`` and X axis (rest frame, metres): the cylinder runs along the
    bone's direction through the vertices' centroid and spans them along it (both ends
    at ``percentile``). The vertices, by their position along the axis, are cut into up
    to :data:`PROFILE_STATIONS` slices of about equal count (about
    :data:`MIN_SLICE_VERTICES` or more each); a slice's station is its median position
    along the axis and its semi-axes, along X and along the third axis, are at
    ``percentile`` of its distances. Raises
    ``ValueError`` naming the bone for a part without vertices or a bone without length."""
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if len(vertices) == 0:
        raise ValueError(f"body volume of {bone!r}: the part has no vertices")
    direction = np.asarray(tail, float) - np.asarray(head, float)
    if np.linalg.norm(direction) < 1e-9:
        raise ValueError(f"body volume of {bone!r}: the bone has no length")
    axis = direction / np.linalg.norm(direction)
    e1 = np.asarray(x_axis, float) - np.dot(x_axis, axis) * axis
    if np.linalg.norm(e1) < 1e-9:
        raise ValueError(f"body volume of {bone!r}: its X axis lies along the bone")
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    centre = vertices.mean(axis=0)
    rel = vertices - centre
    along = rel @ axis
    begin, end = np.percentile(along, [100.0 - percentile, percentile])
    across = np.abs(np.stack((rel @ e1, rel @ e2), axis=1))  # (V, 2)
    count = int(np.clip(len(vertices) // MIN_SLICE_VERTICES, 1, PROFILE_STATIONS))
    # Slices by value, not by rank: a ring of vertices at one height (to 0.1 mm) falls
    # wholly in one slice, so float noise in a mesh (Blender stores float32) cannot split
    # it differently.
    key = np.round(along, 4)
    bounds = np.quantile(key, np.arange(1, count) / count, method="lower")
    slice_of = np.searchsorted(bounds, key, side="left")
    stations, radii = [], []
    for k in range(count):
        piece = np.flatnonzero(slice_of == k)
        if len(piece) == 0:
            continue
        station = float(np.median(along[piece])) - float(begin)
        semi = np.percentile(across[piece], percentile, axis=0)
        if stations and station <= stations[-1] + 1e-9:  # a tie: one station, the wider
            radii[-1] = np.maximum(radii[-1], semi)
            continue
        stations.append(station)
        radii.append(semi)
    radii = np.maximum(np.array(radii), 1e-4)  # a flat part still has a wall
    return BodyVolume(
        bone,
        centre + axis * float(begin),
        axis,
        float(end - begin),
        np.stack((e1, e2)),
        radii,
        np.array(stations),
    )
