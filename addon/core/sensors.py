"""The sensor model: seven attention points and the strain-gauge channels.

Each attention point (waist, neck base, head, both hands, both feet) has a position in
metres and an orientation quaternion (w, x, y, z, sensor frame to studio frame) in the
studio frame with Blender axes (right-handed, Z up, floor Z = 0, performer initially
facing -Y), plus a valid flag. The strain channels (raw, [0, 1]) are a separate array.
Arrays carry a leading frame axis N: one live frame is N = 1, a take N = 18,000.
"""

from __future__ import annotations

import math

import numpy as np

from ...common import rotation_arrays as quat

# The sensor order, indices and the samples type are the body vocabulary (lucy_live.common.body),
# shared with the bridge that produces them.
from ...common.body import POINT_COUNT, SensorSamples


class HoldLastValid:
    """Replaces invalid or non-finite readings by the last valid one, across calls.

    Before any valid reading of a sensor, its reference-pose reading is used
    (``fallback_positions`` (7, 3) metres, ``fallback_orientations`` (7, 4) (w, x, y, z),
    the identity by default). Vectorised: a whole take is filled in one call.

    Every replaced reading is counted by reason in :attr:`replaced`: ``flagged`` (the
    device or the link said it is not valid), ``non_finite`` (NaN or infinity in it: the
    core never solves with one) and ``no_direction`` (a zero-length quaternion).
    """

    def __init__(
        self, fallback_positions: np.ndarray, fallback_orientations: np.ndarray | None = None
    ) -> None:
        self.last_positions = (
            np.asarray(fallback_positions, dtype=float).reshape(POINT_COUNT, 3).copy()
        )
        if fallback_orientations is None:
            fallback_orientations = np.broadcast_to(quat.IDENTITY, (POINT_COUNT, 4))
        self.last_orientations = (
            np.asarray(fallback_orientations, dtype=float).reshape(POINT_COUNT, 4).copy()
        )
        self.replaced = {"flagged": 0, "non_finite": 0, "no_direction": 0}

    def __call__(self, frames: SensorSamples) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 7, 3) and unit orientations (N, 7, 4) with gaps filled."""
        pos = frames.positions
        q = frames.orientations
        finite = np.all(np.isfinite(pos), axis=-1) & np.all(np.isfinite(q), axis=-1)
        directed = np.linalg.norm(np.nan_to_num(q), axis=-1) > 1e-6
        ok = frames.valid & finite & directed
        if not ok.all():
            replaced = self.replaced
            replaced["flagged"] += int(np.count_nonzero(~frames.valid))
            replaced["non_finite"] += int(np.count_nonzero(frames.valid & ~finite))
            replaced["no_direction"] += int(np.count_nonzero(frames.valid & finite & ~directed))
        if ok.all():
            q = quat.normalise(q)
        else:
            n = len(pos)
            # Index of the latest valid frame at or before each frame (-1: none yet).
            index = np.where(ok, np.arange(n)[:, None], -1)
            np.maximum.accumulate(index, axis=0, out=index)
            safe = np.maximum(index, 0)
            sensors = np.arange(POINT_COUNT)[None, :]
            filled_pos = pos[safe, sensors]
            filled_q = q[safe, sensors]
            before = index < 0
            pos = np.where(before[..., None], self.last_positions, filled_pos)
            q = quat.normalise(np.where(before[..., None], self.last_orientations, filled_q))
        self.last_positions = pos[-1].copy()
        self.last_orientations = q[-1].copy()
        return pos, q

    def step(self, frames: SensorSamples) -> tuple[list[list[float]], list[list[float]]]:
        """Float twin of :meth:`__call__` for one frame (N = 1): positions (7 lists of
        3, metres) and unit orientations (7 lists of 4, w x y z), same state, same rule
        (every orientation is normalised, a held one too). The live solver's fast path."""
        positions = frames.positions[0].tolist()
        orientations = frames.orientations[0].tolist()
        valid = frames.valid[0].tolist()
        last_positions = None
        last_orientations = None
        isfinite = math.isfinite
        for i in range(POINT_COUNT):
            p, q = positions[i], orientations[i]
            w, x, y, z = q
            # A finite sum means all seven are finite (NaN and inf propagate); only when it
            # is not are they checked one by one (huge finite values can overflow the sum).
            finite = isfinite(p[0] + p[1] + p[2] + w + x + y + z) or all(
                isfinite(v) for v in (*p, *q)
            )
            directed = finite and math.sqrt(w * w + x * x + y * y + z * z) > 1e-6
            ok = valid[i] and directed
            if not ok:
                reason = (
                    "flagged" if not valid[i] else "non_finite" if not finite else ("no_direction")
                )
                self.replaced[reason] += 1
                if last_positions is None:
                    last_positions = self.last_positions.tolist()
                    last_orientations = self.last_orientations.tolist()
                positions[i] = last_positions[i]
                w, x, y, z = last_orientations[i]
            n = math.sqrt(w * w + x * x + y * y + z * z)  # as quaternions.normalise
            orientations[i] = [w / n, x / n, y / n, z / n] if n > 1e-12 else [1.0, 0.0, 0.0, 0.0]
        self.last_positions = np.array(positions)
        self.last_orientations = np.array(orientations)
        return positions, orientations
