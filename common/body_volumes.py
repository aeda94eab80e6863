"""A character's body as a few solid volumes: what a hand or forearm must not go into.

Each body part (pelvis, ribcage, thigh...) is an elliptic cylinder along its bone's
direction, fitted to the part's rest mesh: it spans the mesh along the bone and its two
semi-axes are a high percentile of the vertices' distances from the axis, so a rib's tip
or a spinous process does not inflate it. The retargeting solver keeps the palms out of
them (``addon/core/solver``) and the quality bench measures how deep hands and forearms
go in (``quality/metrics.penetration_depths``); both read the volumes from here.

Frames and units: everything in the character's rest frame (metres, Blender axes, the
character facing -Y). A volume rides its bone: a point is carried into the rest frame by
the inverse of the bone's pose (its rotation relative to rest, (w, x, y, z), about its
head) before it is tested. numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FIT_PERCENTILE = 90.0
"""The percentile of the mesh's extent a volume's ends and semi-axes are taken at."""


@dataclass(frozen=True)
class BodyVolume:
    """An elliptic cylinder of the rest frame (metres): from ``start`` (3,) along the unit
    ``axis`` (3,) for ``length``; semi-axes ``radii`` (2,) along the unit rows of
    ``basis`` (2, 3), both perpendicular to the axis. ``bone``: the bone it rides."""

    bone: str
    start: np.ndarray
    axis: np.ndarray
    length: float
    basis: np.ndarray
    radii: np.ndarray

    def _local(self, points: np.ndarray):
        rel = np.asarray(points, dtype=float) - self.start
        across = rel @ self.basis.T
        return rel @ self.axis, across[..., 0], across[..., 1]

    def depth(self, points: np.ndarray) -> np.ndarray:
        """How deep (...,) metres the rest-frame ``points`` (..., 3) are inside (0 outside):
        the distance to the wall along the radial direction, or to the nearer end where
        that is nearer."""
        along, a, b = self._local(points)
        radial = np.hypot(a, b)
        wall = self.wall_radius(a, b)
        depth = np.minimum(wall - radial, np.minimum(along, self.length - along))
        return np.maximum(depth, 0.0)

    def wall_radius(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The wall's distance from the axis (metres) in the direction of the offsets
        (``a``, ``b``) along the basis; the smaller semi-axis on the axis itself."""
        ra, rb = float(self.radii[0]), float(self.radii[1])
        rho = np.hypot(np.asarray(a) / ra, np.asarray(b) / rb)
        radial = np.hypot(a, b)
        return np.where(rho > 1e-9, radial / np.maximum(rho, 1e-9), min(ra, rb))

    def push_out(self, points: np.ndarray) -> np.ndarray:
        """``points`` (..., 3) with those inside moved out to the wall along their radial
        direction (the ends are open: a hand is never pushed along a thigh); points
        outside are returned as they are. A point on the axis goes out along the first
        basis row."""
        points = np.asarray(points, dtype=float)
        along, a, b = self._local(points)
        inside = (along > 0.0) & (along < self.length)
        radial = np.hypot(a, b)
        wall = self.wall_radius(a, b)
        inside &= radial < wall
        if not np.any(inside):
            return points
        on_axis = radial < 1e-9
        ua = np.where(on_axis, 1.0, a / np.maximum(radial, 1e-9))
        ub = np.where(on_axis, 0.0, b / np.maximum(radial, 1e-9))
        wall = np.where(on_axis, float(self.radii[0]), wall)
        shift = (wall - radial)[..., None] * (
            ua[..., None] * self.basis[0] + ub[..., None] * self.basis[1]
        )
        return np.where(inside[..., None], points + shift, points)


def fit_body_volume(
    bone: str, vertices: np.ndarray, head, tail, x_axis, percentile: float = FIT_PERCENTILE
) -> BodyVolume:
    """The volume of a body part from its rest mesh ``vertices`` (V, 3) and its bone's
    rest ``head``, ``tail`` and X axis (rest frame, metres): the cylinder runs along the
    bone's direction through the vertices' centroid, spans them along it and takes its
    semi-axes along X and along the third axis, both at ``percentile``. Raises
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
    radii = np.array([np.percentile(np.abs(rel @ e), percentile) for e in (e1, e2)])
    radii = np.maximum(radii, 1e-4)  # a flat part still has a wall
    return BodyVolume(
        bone,
        centre + axis * float(begin),
        axis,
        float(end - begin),
        np.stack((e1, e2)),
        radii.astype(float),
    )
