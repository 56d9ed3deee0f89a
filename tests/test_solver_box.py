import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import tssw
from tests.test_solver import forward_differences
from tssw.region import face_region, roi_node_mask
from tssw.solver_box import fft_friendly_box, tssw_step_box


def test_box_step_equals_the_restricted_direct_solve():
    g = tssw.LatticeGrid(720, 1280, 6)
    m, n = g.shape
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(500, 800, 66), rng.uniform(200, 500, 66)]
    z = rng.normal(0, 3, (66, 2))
    prev = tssw.mba(g, pts, z)
    box = fft_friendly_box(roi_node_mask(g, face_region(pts, 720, 1280, 6).roi))
    dx, dy = forward_differences(m, n)
    w = g.weights(pts)
    a = (sp.identity(m * n) + 0.8 * (dx.T @ dx + dy.T @ dy) + 5 * (w.T @ w)).tocsr()
    for b in (box, (0, 30, 0, 40)):  # inside the lattice, and touching its border
        psi, info = tssw_step_box(g, prev, pts, z, b, 0.8, 5.0, rtol=1e-10)
        r0, r1, c0, c1 = b
        idx = (np.arange(r0, r1)[:, None] * n + np.arange(c0, c1)[None, :]).ravel()
        ab = a[idx][:, idx].tocsc()
        ref = np.stack(
            [spla.spsolve(ab, (prev[c].ravel() + 5 * (w.T @ z[:, c]))[idx]) for c in (0, 1)]
        )
        got = psi.reshape(2, -1)[:, idx]
        assert np.linalg.norm(got - ref) / np.linalg.norm(ref) < 1e-8
        outside = np.setdiff1d(np.arange(m * n), idx)
        assert not np.any(psi.reshape(2, -1)[:, outside])
        assert info.converged and info.iterations < 40


def test_fft_friendly_box_covers_the_mask():
    mask = np.zeros((67, 117), bool)
    mask[10:52, 30:71] = True
    r0, r1, c0, c1 = fft_friendly_box(mask)
    assert r0 <= 10 and r1 >= 52 and c0 <= 30 and c1 >= 71
    assert 0 <= r0 and r1 <= 67 and 0 <= c0 and c1 <= 117
