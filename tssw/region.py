"""The face's region of interest and the zero-displacement ring that pins the background.

A face edit must not move the background. MBA from level 0 spreads an edit over the whole
frame, and the TSSW smoothness term diffuses it further every frame, so the warper adds
zero-displacement points on a rectangle around the face (the *ring*) and evaluates the
surfaces only inside the ring grown by the spline support (the *ROI*). Outside the ROI the
output is the input pixel for pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FaceRegion:
    """Where a frame's edit lives.

    Attributes
    ----------
    face_box : (x0, y0, x1, y1) floats
        Bounding box of the finite points of ``Q`` and ``P``.
    ring : ndarray, shape (R, 2)
        Zero-displacement anchor points ``(x, y)`` around the face (may lie outside the
        image; the solvers drop those).
    roi : (x0, y0, x1, y1) ints
        Pixel box (end exclusive), clipped to the image, in which surfaces are evaluated.
    start_level : int
        Coarsest MBA level: its cells are small enough that MBA's support ends inside the
        ROI.
    ring_roi : (x0, y0, x1, y1) ints
        The ring's box grown by two finest cells: where the TSSW lattice is kept non-zero
        (the ring pins the field to zero, so beyond it only MBA's coarse levels would spill).
    """

    face_box: tuple[float, float, float, float]
    ring: np.ndarray
    roi: tuple[int, int, int, int]
    start_level: int
    ring_roi: tuple[int, int, int, int]


def face_region(
    points: np.ndarray,
    height: int,
    width: int,
    level: int,
    ring_gap: float = 0.2,
    coarse_fraction: float = 0.125,
) -> FaceRegion:
    """Ring, ROI and MBA start level for the finite points of one frame.

    Parameters
    ----------
    points : ndarray, shape (K, 2)
        ``(x, y)`` pixels of the landmarks and targets together (NaN rows ignored).
    height, width : int
        Image size.
    level : int
        Finest lattice level; its spacing sets the ring's point density.
    ring_gap : float
        Gap between the face box and the ring, as a fraction of the face size.
    coarse_fraction : float
        The coarsest MBA spacing is at most this fraction of the face size.

    Returns
    -------
    FaceRegion
    """
    pts = np.asarray(points, dtype=float)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        raise ValueError("no usable point: every point is NaN")
    x0, y0 = pts.min(axis=0)
    x1, y1 = pts.max(axis=0)
    size = max(x1 - x0, y1 - y0, 8.0)
    short = min(height, width)
    fine = short / 2**level
    gap = max(ring_gap * size, 2 * fine)
    rx0, ry0, rx1, ry1 = x0 - gap, y0 - gap, x1 + gap, y1 + gap
    ring = _rectangle_points(rx0, ry0, rx1, ry1, step=fine)

    # Coarsest level whose spacing is <= coarse_fraction * size (and never finer than the
    # finest level).
    want = max(coarse_fraction * size, fine)
    start = int(np.clip(np.ceil(np.log2(short / want)), 0, level))
    coarse = short / 2**start

    # MBA at a level only sets the 4x4 nodes around its data points, so a level's surface
    # vanishes beyond two of its cells from the outermost point (the ring).
    def grown(g):
        return (
            int(max(0, np.floor(rx0 - g))),
            int(max(0, np.floor(ry0 - g))),
            int(min(width, np.ceil(rx1 + g) + 1)),
            int(min(height, np.ceil(ry1 + g) + 1)),
        )

    return FaceRegion((x0, y0, x1, y1), ring, grown(2 * coarse + fine), start, grown(2 * fine))


def _rectangle_points(x0, y0, x1, y1, step):
    """Points every ``step`` pixels (or closer) along a rectangle's boundary, (R, 2)."""
    nx = max(int(np.ceil((x1 - x0) / step)), 1)
    ny = max(int(np.ceil((y1 - y0) / step)), 1)
    xs = np.linspace(x0, x1, nx + 1)
    ys = np.linspace(y0, y1, ny + 1)[1:-1]
    top = np.c_[xs, np.full_like(xs, y0)]
    bottom = np.c_[xs, np.full_like(xs, y1)]
    left = np.c_[np.full_like(ys, x0), ys]
    right = np.c_[np.full_like(ys, x1), ys]
    return np.vstack([top, bottom, left, right])


def roi_node_mask(grid, roi) -> np.ndarray:
    """Boolean (m, n) mask of control nodes whose support meets the ROI's pixels."""
    x0, y0, x1, y1 = roi
    xs, ys = grid.node_positions()
    s = grid.spacing
    cols = (xs > x0 - 2 * s) & (xs < x1 - 1 + 2 * s)
    rows = (ys > y0 - 2 * s) & (ys < y1 - 1 + 2 * s)
    return rows[:, None] & cols[None, :]
