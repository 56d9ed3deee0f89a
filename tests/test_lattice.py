import numpy as np
import pytest
import scipy.sparse as sp

import tssw
from tssw.lattice import bspline_basis


def test_shape_and_spacing_follow_method_md():
    g = tssw.LatticeGrid(720, 1280, level=6)
    assert g.spacing == pytest.approx(11.25)
    assert g.shape == (67, 117)


def test_basis_sums_to_one_and_is_nonnegative():
    u = np.linspace(0, 1, 101)
    b = bspline_basis(u)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-15)
    assert (b >= 0).all()


def test_weights_are_sparse_rows_of_sixteen_that_sum_to_one():
    g = tssw.LatticeGrid(240, 320, 5)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(0, 319, 50), rng.uniform(0, 239, 50)]
    w = g.weights(pts)
    assert sp.isspmatrix_csr(w) and w.shape == (50, g.size)
    assert (np.diff(w.indptr) == 16).all()
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)


@pytest.mark.parametrize("hw", [(240, 320), (513, 300), (101, 101)])
def test_refinement_is_exact(hw):
    h, w = hw
    rng = np.random.default_rng(1)
    g = tssw.LatticeGrid(h, w, 3)
    psi = rng.normal(size=(2,) + g.shape)
    fine = g.refine(psi)
    assert fine.shape == (2,) + g.finer().shape
    pts = np.c_[rng.uniform(0, w - 1, 500), rng.uniform(0, h - 1, 500)]
    pts = np.vstack([pts, [[0, 0], [w - 1, h - 1], [w - 1, 0]]])
    np.testing.assert_allclose(g.finer().evaluate(fine, pts), g.evaluate(psi, pts), atol=1e-12)


def test_surface_agrees_with_evaluate_at_pixel_centres():
    g = tssw.LatticeGrid(120, 170, 4)
    rng = np.random.default_rng(2)
    psi = rng.normal(size=(2,) + g.shape)
    surf = g.surface(psi)
    assert surf.dtype == np.float32 and surf.shape == (2, 120, 170)
    yy, xx = np.mgrid[0:120, 0:170]
    pts = np.c_[xx.ravel(), yy.ravel()]
    vals = g.evaluate(psi, pts)
    np.testing.assert_allclose(surf[0].ravel(), vals[:, 0], atol=1e-4)
    np.testing.assert_allclose(surf[1].ravel(), vals[:, 1], atol=1e-4)
    roi = (30, 40, 90, 100)
    np.testing.assert_allclose(g.surface(psi, roi), surf[:, 40:100, 30:90], atol=1e-5)


def test_bad_arguments_raise_value_errors():
    with pytest.raises(ValueError, match="image size"):
        tssw.LatticeGrid(0, 10)
    g = tssw.LatticeGrid(64, 64, 3)
    with pytest.raises(ValueError, match="lattice shape"):
        g.evaluate(np.zeros((3, 3)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"\(K, 2\)"):
        g.weights(np.zeros((4, 3)))
