"""One rotation module for the bridge and the add-on core."""

from __future__ import annotations

import numpy as np

from lucy_live.addon.core import quaternions as core_quaternions
from lucy_live.bridge import quaternions


def test_the_core_uses_the_bridge_module_itself():
    for name in quaternions.__all__:
        assert getattr(core_quaternions, name) is getattr(quaternions, name), name


def test_public_names_are_all_exported():
    public = {
        n
        for n in dir(quaternions)
        if not n.startswith("_")
        and callable(getattr(quaternions, n))
        and getattr(quaternions, n).__module__ == quaternions.__name__
    }
    assert public <= set(quaternions.__all__)


def test_round_trips():
    rng = np.random.default_rng(3)
    a = quaternions.normalise(rng.normal(size=(50, 4)))
    v = rng.normal(size=(50, 3))
    np.testing.assert_allclose(
        quaternions.from_matrix(quaternions.to_matrix(a)), quaternions.positive_w(a)
    )
    back = quaternions.rotate_inverse(a, quaternions.rotate(a, v))
    np.testing.assert_allclose(back, v, atol=1e-12)
