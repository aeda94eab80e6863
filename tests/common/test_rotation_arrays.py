"""The array rotation module both programs use (``common/rotation_arrays.py``)."""

from __future__ import annotations

import numpy as np

from lucy_live.common import rotation_arrays as quaternions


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
