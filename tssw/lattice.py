"""Cubic B-spline control lattices over an image: geometry, basis, evaluation, refinement.

Conventions (method.md): an image has ``H`` rows and ``W`` columns; a point is ``(x, y)``
in pixels, 0-based. Level ``h`` has spacing ``s = min(H, W) / 2**h`` and a lattice of
``m = ceil((H-1)/s) + 3`` rows by ``n = ceil((W-1)/s) + 3`` columns; control node ``(a, b)``
sits at pixel ``((b-1)*s, (a-1)*s)``. Lattices are indexed ``[row, col]`` = ``[a, b]``.
"""

from __future__ import annotations

import functools
import math
from functools import cached_property

import numpy as np
import scipy.sparse as sp


def bspline_basis(u: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline basis functions.

    Parameters
    ----------
    u : ndarray, shape (...)
        Local coordinate in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``B0..B3`` at ``u``; they sum to 1.
    """
    u = np.asarray(u, dtype=float)
    u2 = u * u
    u3 = u2 * u
    return np.stack(
        [(1 - u) ** 3 / 6, (3 * u3 - 6 * u2 + 4) / 6, (-3 * u3 + 3 * u2 + 3 * u + 1) / 6, u3 / 6],
        axis=-1,
    )


@functools.lru_cache(maxsize=64)
def _refine_1d(n_coarse: int, n_fine: int) -> np.ndarray:
    """Exact dyadic refinement in 1D: fine node ``2a-1+d`` gets ``(1,4,6,4,1)/8`` of ``a``.

    Fine indices outside ``[0, n_fine)`` belong to basis functions whose support misses the
    image, so dropping them keeps the refinement exact on the image. Dense (n_fine,
    n_coarse) and read-only, cached per size: MBA refines every level of every frame, and
    building a sparse matrix each time cost more than the product.
    """
    taps = np.array([1.0, 4.0, 6.0, 4.0, 1.0]) / 8.0
    a = np.repeat(np.arange(n_coarse), 5)
    d = np.tile(np.arange(-2, 3), n_coarse)
    rows = 2 * a - 1 + d
    vals = np.tile(taps, n_coarse)
    keep = (rows >= 0) & (rows < n_fine)
    out = np.zeros((n_fine, n_coarse))
    out[rows[keep], a[keep]] = vals[keep]
    out.flags.writeable = False
    return out


class LatticeGrid:
    """The control-lattice geometry of one level over an ``height x width`` image.

    Parameters
    ----------
    height, width : int
        Image size in pixels (rows, columns).
    level : int, default 6
        Hierarchy level ``h``; the spacing is ``min(H, W) / 2**h`` pixels.

    Attributes
    ----------
    shape : tuple of int
        ``(m, n)``: lattice rows and columns.
    spacing : float
        Distance between control nodes in pixels.
    """

    def __init__(self, height: int, width: int, level: int = 6):
        if int(height) != height or int(width) != width or height < 2 or width < 2:
            raise ValueError(f"image size must be integers >= 2, got {height}x{width}")
        if int(level) != level or level < 0 or level > 12:
            raise ValueError(f"level must be an integer in 0..12, got {level}")
        self.height, self.width, self.level = int(height), int(width), int(level)
        self.spacing = min(self.height, self.width) / 2**self.level
        s = self.spacing
        self.shape = (
            math.ceil((self.height - 1) / s) + 3,
            math.ceil((self.width - 1) / s) + 3,
        )

    def __repr__(self) -> str:
        return f"LatticeGrid({self.height}, {self.width}, level={self.level})"

    @property
    def size(self) -> int:
        """Number of control values per direction, ``m * n``."""
        return self.shape[0] * self.shape[1]

    def coarser(self) -> LatticeGrid:
        """The grid one level coarser (same image)."""
        return LatticeGrid(self.height, self.width, self.level - 1)

    def finer(self) -> LatticeGrid:
        """The grid one level finer (same image)."""
        return LatticeGrid(self.height, self.width, self.level + 1)

    # -- basis along one axis -------------------------------------------------------------
    def _cell(self, coord: np.ndarray, nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """First node index and local coordinate of 1-D positions (clamped at the far end)."""
        g = np.asarray(coord, dtype=float) / self.spacing
        i = np.clip(np.floor(g).astype(np.int64), 0, nodes - 4)
        return i, g - i

    def axis_matrix(self, coords: np.ndarray, axis: int) -> sp.csr_matrix:
        """Basis matrix along one axis.

        Parameters
        ----------
        coords : ndarray, shape (L,)
            Pixel positions along the axis (y for ``axis=0``, x for ``axis=1``).
        axis : {0, 1}
            0 for rows (``m`` nodes), 1 for columns (``n`` nodes).

        Returns
        -------
        scipy.sparse.csr_matrix, shape (L, m) or (L, n)
            Four non-zeros per row.
        """
        nodes = self.shape[axis]
        coords = np.asarray(coords, dtype=float)
        i, u = self._cell(coords, nodes)
        cols = i[:, None] + np.arange(4)
        rows = np.repeat(np.arange(len(coords)), 4)
        return sp.csr_matrix(
            (bspline_basis(u).ravel(), (rows, cols.ravel())), shape=(len(coords), nodes)
        )

    # -- scattered points -----------------------------------------------------------------
    def weight_entries(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The non-zeros of :meth:`weights`, row by row: each point's 16 nodes and weights.

        Parameters
        ----------
        points : ndarray, shape (K, 2)
            ``(x, y)`` pixels, expected inside the image.

        Returns
        -------
        nodes : ndarray of int64, shape (K, 16)
            Indices into the flattened (row-major) lattice; distinct within a row.
        values : ndarray, shape (K, 16)
            The B-spline weights; each row sums to 1.
        """
        pts = _as_points(points)
        m, n = self.shape
        i, v = self._cell(pts[:, 1], m)
        j, u = self._cell(pts[:, 0], n)
        by, bx = bspline_basis(v), bspline_basis(u)
        vals = (by[:, :, None] * bx[:, None, :]).reshape(len(pts), 16)
        cols = (i[:, None] + np.arange(4))[:, :, None] * n + (j[:, None] + np.arange(4))[:, None, :]
        return cols.reshape(len(pts), 16), vals

    def weights(self, points: np.ndarray) -> sp.csr_matrix:
        """The B-spline weight matrix ``W`` of Eq. 5.

        Parameters
        ----------
        points : ndarray, shape (K, 2)
            ``(x, y)`` pixels, expected inside the image.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (K, m*n)
            Row ``k`` holds the 16 weights of point ``k`` on the flattened (row-major)
            lattice, so ``W @ psi.ravel()`` evaluates the surface at the points.
        """
        cols, vals = self.weight_entries(points)
        k = len(cols)
        return sp.csr_matrix(
            (vals.ravel(), cols.ravel(), np.arange(0, 16 * k + 1, 16)), shape=(k, self.size)
        )

    def evaluate(self, psi: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Surface values at points.

        Parameters
        ----------
        psi : ndarray, shape (m, n) or (2, m, n)
            One lattice, or the horizontal and vertical lattices.
        points : ndarray, shape (K, 2)
            ``(x, y)`` pixels.

        Returns
        -------
        ndarray, shape (K,) or (K, 2)
        """
        psi = self._check_lattice(psi)
        cols, vals = self.weight_entries(points)
        if psi.ndim == 2:
            return (psi.ravel()[cols] * vals).sum(axis=1)
        flat = psi.reshape(psi.shape[0], -1)
        return np.ascontiguousarray((flat[:, cols] * vals).sum(axis=2).T)

    # -- dense surfaces -------------------------------------------------------------------
    @cached_property
    def _dense_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Dense float32 basis matrices ``By`` (H, m) and ``Bx`` (W, n) at pixel centres."""
        by = self.axis_matrix(np.arange(self.height), 0).toarray().astype(np.float32)
        bx = self.axis_matrix(np.arange(self.width), 1).toarray().astype(np.float32)
        return by, bx

    def surface(self, psi: np.ndarray, roi: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """Dense surface at pixel centres, computed separably as ``By @ psi @ Bx.T``.

        Parameters
        ----------
        psi : ndarray, shape (m, n) or (2, m, n)
        roi : (x0, y0, x1, y1), optional
            Compute only pixels ``x0 <= x < x1``, ``y0 <= y < y1``.

        Returns
        -------
        ndarray, float32, shape (H, W) / (2, H, W), or the ROI's size
        """
        psi = self._check_lattice(psi)
        x0, y0, x1, y1 = (0, 0, self.width, self.height) if roi is None else roi
        by, bx = self._dense_axes
        # Each pixel row/column touches 4 consecutive nodes: slice the lattice to the nodes
        # the ROI touches so the products are small dense float32 ones.
        r0, r1 = self._cell(np.array([y0, y1 - 1]), self.shape[0])[0] + (0, 4)
        c0, c1 = self._cell(np.array([x0, x1 - 1]), self.shape[1])[0] + (0, 4)
        by_r = by[y0:y1, r0:r1]
        bx_r = bx[x0:x1, c0:c1]
        lat = psi.reshape((-1,) + self.shape)[:, r0:r1, c0:c1].astype(np.float32)
        out = np.empty((lat.shape[0], y1 - y0, x1 - x0), np.float32)
        for k in range(lat.shape[0]):
            np.matmul(by_r @ lat[k], bx_r.T, out=out[k])
        return out[0] if psi.ndim == 2 else out

    def active_roi(self, psi: np.ndarray, eps: float) -> tuple[int, int, int, int] | None:
        """Pixel box outside which ``|surface| < eps`` for every direction, or None.

        B-spline weights are non-negative and sum to 1, so a pixel's value is bounded by
        the largest of its 16 nodes: pixels whose nodes are all below ``eps`` are below it.

        Parameters
        ----------
        psi : ndarray, shape (m, n) or (2, m, n)
        eps : float

        Returns
        -------
        (x0, y0, x1, y1) or None when the whole surface is below ``eps``.
        """
        psi = self._check_lattice(psi)
        big = np.abs(psi.reshape((-1,) + self.shape)).max(axis=0) >= eps
        if not big.any():
            return None
        rows = np.flatnonzero(big.any(axis=1))
        cols = np.flatnonzero(big.any(axis=0))
        s = self.spacing
        # node a influences pixels strictly between (a-3)s and (a+1)s
        return (
            int(max(0, np.floor((cols[0] - 3) * s))),
            int(max(0, np.floor((rows[0] - 3) * s))),
            int(min(self.width, np.ceil((cols[-1] + 1) * s) + 1)),
            int(min(self.height, np.ceil((rows[-1] + 1) * s) + 1)),
        )

    # -- refinement -----------------------------------------------------------------------
    def refine(self, psi: np.ndarray) -> np.ndarray:
        """The exact lattice one level finer that defines the same surface.

        Parameters
        ----------
        psi : ndarray, shape (m, n) or (2, m, n)

        Returns
        -------
        ndarray, shape of ``self.finer().shape`` (with the leading 2 if given)
        """
        psi = self._check_lattice(psi)
        fine = self.finer()
        ry = _refine_1d(self.shape[0], fine.shape[0])
        rx = _refine_1d(self.shape[1], fine.shape[1])
        return ry @ psi @ rx.T

    def node_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel positions of the control nodes: ``x`` of the columns (n,), ``y`` of rows (m,)."""
        m, n = self.shape
        return (np.arange(n) - 1) * self.spacing, (np.arange(m) - 1) * self.spacing

    def _check_lattice(self, psi: np.ndarray) -> np.ndarray:
        psi = np.asarray(psi, dtype=float)
        if psi.shape[-2:] != self.shape or psi.ndim not in (2, 3):
            raise ValueError(
                f"lattice shape {psi.shape} does not match the grid's {self.shape} "
                "(expected (m, n) or (2, m, n))"
            )
        return psi


def _as_points(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (K, 2) of (x, y), got {pts.shape}")
    return pts
