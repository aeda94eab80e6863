"""The bridge's copy of the rotation utilities must agree with the add-on core's."""

from __future__ import annotations

import numpy as np

from bridge.performers import rotations as bridge_rot
from lucy_live.addon.core import quaternions as core_rot


def test_bridge_copy_agrees_with_core():
    rng = np.random.default_rng(3)
    a = bridge_rot.normalise(rng.normal(size=(50, 4)))
    b = bridge_rot.normalise(rng.normal(size=(50, 4)))
    v = rng.normal(size=(50, 3))
    t = rng.uniform(size=50)
    for name in ("multiply", "slerp"):
        args = (a, b) if name == "multiply" else (a, b, t)
        np.testing.assert_allclose(getattr(bridge_rot, name)(*args), getattr(core_rot, name)(*args))
    np.testing.assert_allclose(bridge_rot.rotate(a, v), core_rot.rotate(a, v))
    np.testing.assert_allclose(bridge_rot.from_two_vectors(v, -v), core_rot.from_two_vectors(v, -v))
    np.testing.assert_allclose(
        bridge_rot.from_matrix(bridge_rot.to_matrix(a)), core_rot.positive_w(a)
    )
