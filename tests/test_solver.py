import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import tssw
from tssw.solver import apply_laplacian, solve_smooth


def forward_differences(m, n):
    def d(k):
        return sp.diags([-np.ones(k - 1), np.ones(k - 1)], [0, 1], shape=(k - 1, k))

    return sp.kron(sp.identity(m), d(n)), sp.kron(d(m), sp.identity(n))


def direct_solve(g, prev, pts, z, alpha, beta):
    m, n = g.shape
    dx, dy = forward_differences(m, n)
    w = g.weights(pts)
    a = (sp.identity(m * n) + alpha * (dx.T @ dx + dy.T @ dy) + beta * (w.T @ w)).tocsc()
    return np.stack(
        [spla.spsolve(a, prev[c].ravel() + beta * (w.T @ z[:, c])).reshape(m, n) for c in (0, 1)]
    )


@pytest.fixture
def problem():
    rng = np.random.default_rng(3)
    h, w = 360, 640
    g = tssw.LatticeGrid(h, w, 6)
    pts = np.c_[rng.uniform(200, 440, 66), rng.uniform(100, 300, 66)]
    z = rng.normal(0, 3, (66, 2))
    prev = tssw.mba(g, pts, z)
    pts2 = pts + rng.normal(0, 1, pts.shape)
    return g, prev, pts2, z


@pytest.mark.parametrize("alpha,beta", [(0.8, 1.0), (0.8, 5.0), (3.0, 20.0)])
def test_step_equals_direct_sparse_solve(problem, alpha, beta):
    g, prev, pts, z = problem
    got, info = tssw.tssw_step(g, prev, pts, z, alpha, beta, return_info=True)
    ref = direct_solve(g, prev, pts, z, alpha, beta)
    assert np.linalg.norm(got - ref) / np.linalg.norm(ref) < 1e-6
    assert info.converged and info.points_used == 66 and info.iterations < 60


def test_step_lowers_the_energy(problem):
    g, prev, pts, z = problem
    psi = tssw.tssw_step(g, prev, pts, z)
    e = tssw.tssw_energy(g, psi, prev, pts, z)
    assert e < tssw.tssw_energy(g, prev, prev, pts, z)
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert e < tssw.tssw_energy(g, psi + 1e-3 * rng.normal(size=psi.shape), prev, pts, z)


def test_paper_sign_would_be_indefinite(problem):
    # method.md: with L = D^T D, (I - alpha L + ...) is indefinite; ours is positive.
    g, *_ = problem
    m, n = g.shape
    dx, dy = forward_differences(m, n)
    lap = dx.T @ dx + dy.T @ dy
    top = spla.eigsh(lap, k=1, which="LA", return_eigenvectors=False)[0]
    assert 1 - 0.8 * top < 0 < 1 + 0.8 * 0


def test_dct_inverse_and_stencil_match_the_matrix():
    rng = np.random.default_rng(4)
    m, n = 9, 13
    dx, dy = forward_differences(m, n)
    lap = dx.T @ dx + dy.T @ dy
    x = rng.normal(size=(m, n))
    np.testing.assert_allclose(apply_laplacian(x).ravel(), lap @ x.ravel(), atol=1e-12)
    y = solve_smooth(x, 0.8)
    np.testing.assert_allclose((sp.identity(m * n) + 0.8 * lap) @ y.ravel(), x.ravel(), atol=1e-10)


def test_missing_and_outside_points_are_counted_and_skipped(problem):
    g, prev, pts, z = problem
    pts = pts.copy()
    pts[0] = np.nan
    pts[1] = (-50, 10)
    psi, info = tssw.tssw_step(g, prev, pts, z, return_info=True)
    assert info.points_used == 64
    ref = direct_solve(g, prev, pts[2:], z[2:], 0.8, 1.0)
    assert np.linalg.norm(psi - ref) / np.linalg.norm(ref) < 1e-6


def test_malformed_arguments_name_the_problem(problem):
    g, prev, pts, z = problem
    with pytest.raises(ValueError, match="alpha"):
        tssw.tssw_step(g, prev, pts, z, alpha=0)
    with pytest.raises(ValueError, match="beta"):
        tssw.tssw_step(g, prev, pts, z, beta=-1)
    with pytest.raises(ValueError, match="values shape"):
        tssw.tssw_step(g, prev, pts, z[:10])
    with pytest.raises(ValueError, match="lattice shape"):
        tssw.tssw_step(g, prev[:, :5], pts, z)
    with pytest.raises(ValueError, match="no usable point"):
        tssw.tssw_step(g, prev, np.full_like(pts, np.nan), z)
