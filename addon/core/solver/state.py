"""The solver's state: what one frame leaves for the next.

One :class:`SolverState` per stream (a live session, a take being baked): the hold of the
last valid sensor readings, the One Euro filters (chest twist and points), the foot
planter, and the last ankles and time for the planting speed. Both solve paths read and
advance the same state, so a stream may mix single live frames and batches and get the
same poses. :meth:`SolverState.reset` forgets it all (a new take).
"""

from __future__ import annotations

import numpy as np

from ..feet import FootPlanter
from ..filters import OneEuroFilter
from ..sensors import HoldLastValid
from .plan import SolverPlan


class SolverState:
    """Hold, filters, planter and planting-speed memory of one stream (see the module).

    ``twist_filter`` is None when the options turn it off or for the naive baseline (the
    chest then turns as its sensor says); ``last_ankles`` (2, 3) metres and ``last_time``
    seconds are None before the first frame."""

    def __init__(self, plan: SolverPlan, *, filter_twist: bool = True) -> None:
        self.plan = plan
        self.filter_twist = filter_twist
        self.reset()

    def reset(self) -> None:
        """Forget every reading, filter value and planted foot."""
        p, opts = self.plan.profile, self.plan.options
        self.hold = HoldLastValid(p.reference_sensor_positions(), p.sensor_orientations)
        twist = opts.twist_filter if self.filter_twist else None
        self.twist_filter = OneEuroFilter(twist) if twist else None
        self.point_filter = OneEuroFilter(opts.position_filter) if opts.position_filter else None
        self.planter = FootPlanter(2, opts.floor.release_s)
        self.last_ankles: np.ndarray | None = None
        self.last_time: float | None = None
