import numpy as np
import pytest

import tssw


def smooth(x, y):
    return np.sin(x / 90.0) * np.cos(y / 70.0) + 0.3 * (x / 512.0) ** 2


def test_residual_shrinks_level_by_level_to_near_interpolation():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 511, (100, 2))
    z = smooth(pts[:, 0], pts[:, 1])
    g = tssw.LatticeGrid(512, 512, 8)
    psi, res = tssw.mba(g, pts, z, return_residuals=True)
    assert len(res) == 9
    assert all(b <= a + 1e-12 for a, b in zip(res, res[1:], strict=False))
    assert res[-1] < 1e-6
    np.testing.assert_allclose(g.evaluate(psi, pts), z, atol=1e-5)


def test_two_directions_at_once_equal_two_single_fits():
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 199, (30, 2))
    z = rng.normal(size=(30, 2))
    g = tssw.LatticeGrid(200, 200, 5)
    both = tssw.mba(g, pts, z)
    assert both.shape == (2,) + g.shape
    for c in range(2):
        np.testing.assert_allclose(both[c], tssw.mba(g, pts, z[:, c]), atol=1e-12)


def test_nan_and_outside_points_are_left_out():
    g = tssw.LatticeGrid(100, 100, 4)
    pts = np.array([[10.0, 10.0], [50, 50], [np.nan, 3], [500, 20]])
    z = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(tssw.mba(g, pts, z), tssw.mba(g, pts[:2], z[:2]))
    with pytest.raises(ValueError, match="no usable point"):
        tssw.mba(g, pts[2:], z[2:])
