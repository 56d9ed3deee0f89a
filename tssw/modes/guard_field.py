"""The fold guard's field check: the minimum Jacobian determinant of a frame's MBA field.

:func:`field_min_det` fits the multilevel B-spline field taking the targets ``P`` to the
source points ``S`` (ring pinned, :func:`mba_levels`: the warper's fit, level by level)
and samples its determinant every few pixels; :func:`jacobian_det` is the determinant of a
dense ``(2, H, W)`` field. Used by :mod:`tssw.modes.guard`.
"""

from __future__ import annotations

import numpy as np

from tssw.lattice import LatticeGrid, bspline_basis
from tssw.mba import ba_step
from tssw.region import face_region

#: Lattice level of the field check (the warper's default).
LEVEL = 6


def _cells(coord: np.ndarray, spacing: float, nodes: int):
    g = np.asarray(coord, dtype=np.float64) / spacing
    i = np.clip(np.floor(g).astype(np.int64), 0, nodes - 4)
    return i, bspline_basis(g - i)


def _dense_basis(coord: np.ndarray, spacing: float, nodes: int) -> np.ndarray:
    i, b = _cells(coord, spacing, nodes)
    out = np.zeros((len(coord), nodes))
    np.put_along_axis(out, i[:, None] + np.arange(4), b, axis=1)
    return out


def mba_levels(size, points: np.ndarray, values: np.ndarray, start: int, level: int = LEVEL):
    """Multilevel B-spline approximation as a list of (spacing, lattice (2, m, n)) levels.

    The same fit as :func:`tssw.mba.mba` (each level's BA, :func:`tssw.mba.ba_step`, on the
    previous levels' residuals; the sum of the levels' surfaces equals ``mba``'s refined
    lattice), kept level by level: the check samples each level's surface on its own grid.
    """
    H, W = size
    res = np.asarray(values, dtype=np.float64)
    levels = []
    for lv in range(start, level + 1):
        g = LatticeGrid(H, W, lv)
        lat, res = ba_step(g, points, res)
        levels.append((g.spacing, lat))
    return levels


def field_min_det(
    S: np.ndarray, P: np.ndarray, size, *, level: int = LEVEL, step: float | None = None,
    within: np.ndarray | None = None, where: bool = False,
):  # fmt: skip
    """Minimum Jacobian determinant of the MBA field taking ``P`` to ``S`` (ring pinned).

    Parameters
    ----------
    S, P : (K, 2) finite source points and targets.
    size : (height, width) of the frame.
    level : finest lattice level (the warper's).
    step : sampling distance in pixels of the finite differences, over the warper's ROI
        (None: the face's size / 80, at least 3).
    within : (M, 2) polygon, or None: only samples inside its convex hull count (a
        transfer mode composites only the face; a fold outside it is never seen).
    where : also return the (x, y) pixel of the minimum.
    """
    H, W = size
    if step is None:  # about 80 samples across the face: the field is smooth at that scale
        step = max(3.0, float(np.ptp(P, axis=0).max()) / 80.0)
    region = face_region(np.vstack([S, P]), H, W, level)
    pts = np.vstack([P, region.ring])
    vals = np.vstack([S - P, np.zeros_like(region.ring)])
    e = 1.0  # tssw.solver.OUTSIDE_MARGIN_PX
    inside = (pts[:, 0] >= -e) & (pts[:, 0] <= W - 1 + e) & (pts[:, 1] >= -e)
    inside &= pts[:, 1] <= H - 1 + e
    none = (1.0, None) if where else 1.0
    if not inside[: len(P)].any():
        return none
    x0, y0, x1, y1 = region.roi
    if within is not None:  # only the polygon's box is sampled
        wl = np.floor(np.asarray(within).min(axis=0) - step).astype(int)
        wh = np.ceil(np.asarray(within).max(axis=0) + step).astype(int)
        x0, y0 = max(x0, wl[0]), max(y0, wl[1])
        x1, y1 = min(x1, wh[0]), min(y1, wh[1])
    xs = np.arange(x0, x1 - 1, step, dtype=float)
    ys = np.arange(y0, y1 - 1, step, dtype=float)
    if len(xs) < 2 or len(ys) < 2:
        return none
    fx = np.zeros((len(ys), len(xs)))
    fy = np.zeros_like(fx)
    for s, lat in mba_levels(size, pts[inside], vals[inside], region.start_level, level):
        by = _dense_basis(ys, s, lat.shape[1])
        bx = _dense_basis(xs, s, lat.shape[2])
        fx += by @ lat[0] @ bx.T
        fy += by @ lat[1] @ bx.T
    dfx_dy, dfx_dx = np.gradient(fx, step)
    dfy_dy, dfy_dx = np.gradient(fy, step)
    det = (1 + dfx_dx) * (1 + dfy_dy) - dfx_dy * dfy_dx
    if within is not None:
        import cv2

        poly = (np.asarray(within, dtype=np.float64) - (x0, y0)) / step
        inside = np.zeros(det.shape, np.uint8)
        cv2.fillConvexPoly(inside, cv2.convexHull(np.round(poly).astype(np.int32)), 1)
        if not inside.any():
            return none
        det = np.where(inside > 0, det, np.inf)
    k = int(np.argmin(det))
    low = float(det.flat[k])
    if not where:
        return low
    r, c = np.unravel_index(k, det.shape)
    return low, (float(xs[c]), float(ys[r]))


def jacobian_det(field: np.ndarray) -> np.ndarray:
    """Jacobian determinant (H, W) of ``p -> p + field(p)`` for a (2, H, W) field."""
    fx, fy = np.asarray(field[0], np.float64), np.asarray(field[1], np.float64)
    dfx_dy, dfx_dx = np.gradient(fx)
    dfy_dy, dfy_dx = np.gradient(fy)
    return (1 + dfx_dx) * (1 + dfy_dy) - dfx_dy * dfy_dx
