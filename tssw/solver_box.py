"""The TSSW step on a box of control nodes, with every node outside the box held at zero.

The warper keeps the lattice zero away from the face (the background must not move), so the
unknowns that matter are the nodes whose support meets the face's ROI: about a third of the
lattice at 720p. Minimizing the TSSW energy over those nodes with the others fixed at zero is
the same quadratic restricted to a box. The smoothness term then couples edge nodes to fixed
zeros (a Dirichlet boundary), which the 2-D DST-I diagonalizes exactly, as the DCT-II does the
free (Neumann) boundary of the full lattice; where the box reaches the lattice's own border
that side stays free and the DST inverse is only a preconditioner.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft

from tssw.lattice import LatticeGrid
from tssw.solver import StepInfo, _block_pcg, apply_laplacian, usable_points


def fft_friendly_box(mask: np.ndarray) -> tuple[int, int, int, int]:
    """Bounding box ``(r0, r1, c0, c1)`` of a node mask, grown so the DST sizes are fast.

    The DST-I of length ``N`` runs as an FFT of length ``2(N+1)``; growing ``N`` so that
    ``N+1`` has only small prime factors avoids pocketfft's slow prime-size path (the 720p
    lattice is 67 nodes tall, a prime).
    """
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    m, n = mask.shape
    return (*_grow(int(rows[0]), int(rows[-1]) + 1, m), *_grow(int(cols[0]), int(cols[-1]) + 1, n))


def _grow(a: int, b: int, size: int) -> tuple[int, int]:
    want = scipy.fft.next_fast_len(b - a + 1, real=True) - 1
    b2 = min(size, a + want)
    a2 = max(0, b2 - want)
    return a2, b2


@lru_cache(maxsize=64)
def _dst_eigenvalues(shape: tuple[int, int], alpha: float) -> np.ndarray:
    m, n = shape
    ly = 4 * np.sin(np.pi * np.arange(1, m + 1) / (2 * (m + 1))) ** 2
    lx = 4 * np.sin(np.pi * np.arange(1, n + 1) / (2 * (n + 1))) ** 2
    return 1.0 + alpha * (ly[:, None] + lx[None, :])


def _solve_dirichlet(x: np.ndarray, alpha: float) -> np.ndarray:
    """``(I + alpha L_D)^{-1} x`` for the all-Dirichlet box Laplacian, by the 2-D DST-I."""
    lam = _dst_eigenvalues(x.shape[-2:], float(alpha))
    coef = scipy.fft.dstn(x, type=1, axes=(-2, -1), norm="ortho")
    return scipy.fft.idstn(coef / lam, type=1, axes=(-2, -1), norm="ortho")


def tssw_step_box(
    grid: LatticeGrid,
    psi_prev: np.ndarray,
    points: np.ndarray,
    values: np.ndarray,
    box: tuple[int, int, int, int],
    alpha: float,
    beta: float,
    *,
    rtol: float = 1e-6,
    maxiter: int = 100,
):
    """Minimize the TSSW energy over the nodes ``psi[:, r0:r1, c0:c1]``, the rest fixed at 0.

    Parameters
    ----------
    grid : LatticeGrid
    psi_prev : ndarray, shape (2, m, n)
    points : ndarray, shape (K, 2)
        ``(x, y)`` pixels (NaN or outside the image are left out).
    values : ndarray, shape (K, 2)
    box : (r0, r1, c0, c1)
        Node rows ``r0:r1`` and columns ``c0:c1``.
    alpha, beta : float

    Returns
    -------
    psi : ndarray, shape (2, m, n)
        Zero outside the box.
    info : StepInfo
    """
    r0, r1, c0, c1 = box
    m, n = grid.shape
    pts, z = usable_points(grid, points, values)
    w = grid.weights(pts)
    idx = (np.arange(r0, r1)[:, None] * n + np.arange(c0, c1)[None, :]).ravel()
    w_box = w[:, idx].tocsr()
    wt = w_box.T.tocsr()
    x0 = np.ascontiguousarray(psi_prev[:, r0:r1, c0:c1])
    shape = x0.shape
    # A side of the box with zero-held nodes beyond it adds (psi_edge - 0)^2 to the
    # smoothness term; a side on the lattice's border has nothing beyond it.
    fixed = (r0 > 0, r1 < m, c0 > 0, c1 < n)

    def laplacian(x):
        out = apply_laplacian(x)
        if fixed[0]:
            out[:, 0, :] += x[:, 0, :]
        if fixed[1]:
            out[:, -1, :] += x[:, -1, :]
        if fixed[2]:
            out[:, :, 0] += x[:, :, 0]
        if fixed[3]:
            out[:, :, -1] += x[:, :, -1]
        return out

    def apply_a(x):
        wx = w_box @ x.reshape(shape[0], -1).T
        return x + alpha * laplacian(x) + beta * (wt @ wx).T.reshape(shape)

    b = x0 + beta * (wt @ z).T.reshape(shape)
    sub, iterations, rel = _block_pcg(
        apply_a, lambda r: _solve_dirichlet(r, alpha), b, x0, rtol, maxiter
    )
    psi = np.zeros_like(psi_prev)
    psi[:, r0:r1, c0:c1] = sub
    return psi, StepInfo(iterations, rel, len(pts), bool(rel <= rtol))
