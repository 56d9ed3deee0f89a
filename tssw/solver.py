"""The TSSW energy and its minimizer (one frame step, both directions).

For each direction, with ``psi`` the finest lattice flattened::

    E(psi) = ||psi - psi_prev||^2 + alpha (||Dx psi||^2 + ||Dy psi||^2) + beta ||W psi - z||^2

whose minimizer solves ``(I + alpha L + beta W^T W) psi = psi_prev + beta W^T z`` with
``L = Dx^T Dx + Dy^T Dy``. The paper prints ``- alpha L`` (its Eq. 15); with ``L = D^T D``
that system is indefinite, so we use the plus sign (method.md).

The matrix is applied matrix-free: ``L`` as a 5-point stencil on the lattice, ``W^T W``
through the sparse ``W``. Conjugate gradients are preconditioned with the exact inverse of
``I + alpha L``, which the 2-D DCT-II diagonalizes (``L`` is the Neumann grid Laplacian), so
only the low-rank feature-point term is left for CG to resolve.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.fft

from tssw.lattice import LatticeGrid, _as_points


@dataclass
class StepInfo:
    """What a solve did.

    Attributes
    ----------
    iterations : int
        CG iterations (both directions run together).
    residual : float
        Final relative residual ``max_l ||b_l - A psi_l|| / ||b_l||``.
    points_used : int
        Feature points that entered the constraints (finite and inside the image).
    converged : bool
    """

    iterations: int
    residual: float
    points_used: int
    converged: bool


# Pixel centres span [0, W-1]; detector noise puts landmarks of a face at the border a
# fraction of a pixel beyond them, where the spline is still well defined (its first cell
# reaches one spacing further). Points farther out (a face partly out of view) are dropped.
OUTSIDE_MARGIN_PX = 1.0


def usable_points(grid: LatticeGrid, points: np.ndarray, values: np.ndarray):
    """Drop points that are NaN or outside the image, and values that are NaN.

    A point counts as inside up to ``OUTSIDE_MARGIN_PX`` beyond the outermost pixel centres.

    Parameters
    ----------
    grid : LatticeGrid
    points : ndarray, shape (K, 2)
    values : ndarray, shape (K,) or (K, C)

    Returns
    -------
    points : ndarray, shape (K', 2)
    values : ndarray, shape (K',) or (K', C)
    """
    pts = _as_points(points)
    z = np.asarray(values, dtype=float)
    if z.ndim not in (1, 2) or z.shape[0] != len(pts):
        raise ValueError(f"values shape {z.shape} does not match points shape {pts.shape}")
    finite = np.isfinite(pts).all(axis=1) & np.isfinite(z.reshape(len(pts), -1)).all(axis=1)
    e = OUTSIDE_MARGIN_PX
    inside = (
        (pts[:, 0] >= -e)
        & (pts[:, 0] <= grid.width - 1 + e)
        & (pts[:, 1] >= -e)
        & (pts[:, 1] <= grid.height - 1 + e)
    )
    keep = finite & np.where(finite, inside, False)
    if not keep.any():
        raise ValueError("no usable point: every point is NaN or outside the image")
    return pts[keep], z[keep]


def apply_laplacian(x: np.ndarray) -> np.ndarray:
    """``L x`` for lattices ``x`` of shape (..., m, n), ``L = Dx^T Dx + Dy^T Dy``."""
    out = np.zeros_like(x)
    dx = x[..., :, 1:] - x[..., :, :-1]
    out[..., :, :-1] -= dx
    out[..., :, 1:] += dx
    dy = x[..., 1:, :] - x[..., :-1, :]
    out[..., :-1, :] -= dy
    out[..., 1:, :] += dy
    return out


@lru_cache(maxsize=32)
def _dct_eigenvalues(shape: tuple[int, int], alpha: float) -> np.ndarray:
    """Eigenvalues of ``I + alpha L`` in the DCT-II basis, shape (m, n)."""
    m, n = shape
    ly = 4 * np.sin(np.pi * np.arange(m) / (2 * m)) ** 2
    lx = 4 * np.sin(np.pi * np.arange(n) / (2 * n)) ** 2
    return 1.0 + alpha * (ly[:, None] + lx[None, :])


def solve_smooth(x: np.ndarray, alpha: float) -> np.ndarray:
    """``(I + alpha L)^{-1} x`` exactly, for ``x`` of shape (..., m, n), by the 2-D DCT."""
    lam = _dct_eigenvalues(x.shape[-2:], float(alpha))
    coef = scipy.fft.dctn(x, type=2, axes=(-2, -1), norm="ortho")
    return scipy.fft.idctn(coef / lam, type=2, axes=(-2, -1), norm="ortho")


def tssw_energy(grid, psi, psi_prev, points, values, alpha=0.8, beta=1.0) -> float:
    """The TSSW energy summed over directions (for tests and diagnostics)."""
    psi = np.asarray(psi, dtype=float)
    pts, z = usable_points(grid, points, values)
    fit = grid.evaluate(psi, pts)
    dx = np.diff(psi, axis=-1)
    dy = np.diff(psi, axis=-2)
    return float(
        np.sum((psi - psi_prev) ** 2)
        + alpha * (np.sum(dx**2) + np.sum(dy**2))
        + beta * np.sum((fit - z) ** 2)
    )


def tssw_step(
    grid: LatticeGrid,
    psi_prev: np.ndarray,
    points: np.ndarray,
    values: np.ndarray,
    alpha: float = 0.8,
    beta: float = 1.0,
    *,
    rtol: float = 1e-9,
    maxiter: int = 200,
    return_info: bool = False,
):
    """Minimize the TSSW energy for one frame.

    Parameters
    ----------
    grid : LatticeGrid
        The finest level's grid.
    psi_prev : ndarray, shape (m, n) or (2, m, n)
        The previous frame's lattice(s); also the CG starting point.
    points : ndarray, shape (K, 2)
        Edited feature points ``P_t`` as ``(x, y)`` pixels. NaN rows and points outside the
        image are left out.
    values : ndarray, shape (K,) or (K, 2)
        Backward displacements ``z_t = Q_t - P_t``; ``(K, 2)`` with a ``(2, m, n)`` lattice.
    alpha, beta : float
        Weights of the smoothness and feature-point terms (> 0).
    rtol : float
        Stop when every direction's residual ``||b - A psi|| / ||b||`` is below this. The
        default gives a relative error below 1e-6 against a direct sparse solve.
    maxiter : int
        Iteration cap.
    return_info : bool
        Also return a :class:`StepInfo`.

    Returns
    -------
    psi : ndarray, same shape as ``psi_prev``
    info : StepInfo
        Only with ``return_info``.
    """
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be > 0, got {alpha}")
    if not (np.isfinite(beta) and beta > 0):
        raise ValueError(f"beta must be > 0, got {beta}")
    prev = grid._check_lattice(psi_prev)
    z = np.asarray(values, dtype=float)
    if (prev.ndim == 2) != (z.ndim == 1) or (prev.ndim == 3 and z.shape[-1] != prev.shape[0]):
        raise ValueError(
            f"values shape {z.shape} does not fit lattice shape {prev.shape}: use (K,) with "
            "(m, n) or (K, C) with (C, m, n)"
        )
    pts, z = usable_points(grid, points, z)
    single = prev.ndim == 2
    x0 = prev[None] if single else prev
    zc = z[:, None] if single else z
    w = grid.weights(pts)
    wt = w.T.tocsr()
    shape = x0.shape

    def apply_a(x):
        wx = w @ x.reshape(shape[0], -1).T  # (K, C)
        return x + alpha * apply_laplacian(x) + beta * (wt @ wx).T.reshape(shape)

    b = x0 + beta * (wt @ zc).T.reshape(shape)
    x, iterations, rel = _block_pcg(apply_a, lambda r: solve_smooth(r, alpha), b, x0, rtol, maxiter)
    psi = x[0] if single else x
    if return_info:
        return psi, StepInfo(iterations, rel, len(pts), bool(rel <= rtol))
    return psi


def _block_pcg(apply_a, precondition, b, x0, rtol, maxiter):
    """Preconditioned CG on several right-hand sides at once (independent recurrences).

    Arrays have shape (C, m, n); each of the C systems keeps its own step lengths, but the
    matrix products and the DCTs are batched.
    """
    axes = (1, 2)
    x = x0.copy()
    r = b - apply_a(x)
    bnorm = np.sqrt(np.sum(b * b, axis=axes))
    bnorm[bnorm == 0] = 1.0
    rel = np.sqrt(np.sum(r * r, axis=axes)) / bnorm
    if rel.max() <= rtol:
        return x, 0, float(rel.max())
    zr = precondition(r)
    p = zr.copy()
    rz = np.sum(r * zr, axis=axes)
    it = 0
    for it in range(1, maxiter + 1):  # noqa: B007
        ap = apply_a(p)
        pap = np.sum(p * ap, axis=axes)
        step = np.where(pap > 0, rz / np.where(pap > 0, pap, 1.0), 0.0)
        x += step[:, None, None] * p
        r -= step[:, None, None] * ap
        rel = np.sqrt(np.sum(r * r, axis=axes)) / bnorm
        if rel.max() <= rtol:
            break
        zr = precondition(r)
        rz_new = np.sum(r * zr, axis=axes)
        p = zr + (rz_new / np.where(rz > 0, rz, 1.0))[:, None, None] * p
        rz = rz_new
    return x, it, float(rel.max())
