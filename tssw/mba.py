"""Multilevel B-spline approximation (Lee, Wolberg and Shin 1997).

Frame 1 of a shot gets its lattices from MBA; run on every frame alone it is also the
paper's main baseline.
"""

from __future__ import annotations

import sys
import types

import numpy as np

from tssw.lattice import LatticeGrid
from tssw.solver import usable_points


def ba_level(grid: LatticeGrid, points: np.ndarray, values: np.ndarray) -> np.ndarray:
    """One level of B-spline approximation (the "BA" algorithm).

    Each point ``c`` proposes ``phi_c,kl = w_c,kl z_c / sum_ab w_c,ab^2`` to its 16
    neighbours; a node takes the ``w^2``-weighted mean of the proposals it receives and 0
    where none does.

    Parameters
    ----------
    grid : LatticeGrid
    points : ndarray, shape (K, 2)
        ``(x, y)`` pixels inside the image.
    values : ndarray, shape (K,) or (K, C)

    Returns
    -------
    ndarray, shape (m, n) or (C, m, n)
    """
    return ba_step(grid, points, values)[0]


def ba_step(grid: LatticeGrid, points: np.ndarray, values: np.ndarray):
    """:func:`ba_level` and what its lattice leaves at the points, from one set of weights.

    Returns
    -------
    phi : ndarray, shape (m, n) or (C, m, n)
    residual : ndarray, shape of ``values``
        ``values`` minus the level's surface at the points.
    """
    nodes, w = grid.weight_entries(points)
    z = np.asarray(values, dtype=float)
    w2 = w * w
    # each point's proposal to its 16 nodes, times the w^2 the node weighs it by
    share = w2 * w / w2.sum(axis=1)[:, None]
    m, n = grid.shape
    flat = nodes.ravel()
    den = np.bincount(flat, w2.ravel(), minlength=m * n)
    safe = np.where(den > 0, den, 1.0)
    cols = z[:, None] if z.ndim == 1 else z
    phi = np.empty((cols.shape[1], m * n))
    fit = np.empty_like(cols)
    for c in range(cols.shape[1]):
        num = np.bincount(flat, (share * cols[:, c : c + 1]).ravel(), minlength=m * n)
        phi[c] = np.where(den > 0, num / safe, 0.0)
        fit[:, c] = (phi[c][nodes] * w).sum(axis=1)
    residual = (cols - fit).reshape(z.shape)
    return (phi.reshape(m, n) if z.ndim == 1 else phi.reshape(-1, m, n)), residual


def mba(
    grid: LatticeGrid,
    points: np.ndarray,
    values: np.ndarray,
    start_level: int = 0,
    return_residuals: bool = False,
):
    """Multilevel B-spline approximation with exact refinement between levels.

    Levels ``start_level .. grid.level`` are fitted in turn, each to the residuals the
    previous levels leave at the points; the lattices are accumulated into one finest
    lattice by exact dyadic refinement.

    Parameters
    ----------
    grid : LatticeGrid
        The finest level's grid.
    points : ndarray, shape (K, 2)
        ``(x, y)`` pixels; NaN rows and points outside the image are left out.
    values : ndarray, shape (K,) or (K, 2)
        Values to approximate (e.g. backward displacements ``Q - P``).
    start_level : int, default 0
        The coarsest level. Level 0 has one cell across the short image side, which spreads
        an edit over the whole frame; callers that must keep the background still either
        pin it with zero-valued points or start at a level whose cells are face-sized.
    return_residuals : bool
        Also return the RMS residual at the points after each level.

    Returns
    -------
    psi : ndarray, shape (m, n) or (2, m, n)
        The finest lattice.
    residuals : list of float
        Only with ``return_residuals``.
    """
    pts, z = usable_points(grid, points, values)
    if not 0 <= start_level <= grid.level:
        raise ValueError(f"start_level must be in 0..{grid.level}, got {start_level}")
    residual = z.copy()
    psi = None
    history = []
    for level in range(start_level, grid.level + 1):
        g = LatticeGrid(grid.height, grid.width, level)
        phi, residual = ba_step(g, pts, residual)
        psi = phi if psi is None else g.coarser().refine(psi) + phi
        history.append(float(np.sqrt(np.mean(residual**2))))
    return (psi, history) if return_residuals else psi


class _CallableModule(types.ModuleType):
    """``tssw.mba`` is both this module and the function: ``tssw`` loads its API lazily, so
    once the submodule is imported the package attribute ``mba`` is the module; calling it
    calls :func:`mba`."""

    def __call__(self, *args, **kwargs):
        return mba(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
