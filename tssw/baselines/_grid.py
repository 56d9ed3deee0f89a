"""Evaluate a dense backward field on a coarse grid over a ROI, then upsample bilinearly.

Moving least squares and thin-plate splines cost O(pixels x controls); Schaefer et al.
(2006) evaluate on a coarse grid and interpolate, and so do we.
"""

from __future__ import annotations

import cv2
import numpy as np


def coarse_points(roi, step):
    """Coarse sample positions over ``roi`` = (x0, y0, x1, y1).

    Returns
    -------
    xs : ndarray, shape (nx,)
    ys : ndarray, shape (ny,)
    pts : ndarray, shape (ny * nx, 2)
        ``(x, y)`` of every sample, row-major.
    """
    x0, y0, x1, y1 = roi
    xs = np.arange(x0, x1 - 1 + step, step, dtype=float)
    ys = np.arange(y0, y1 - 1 + step, step, dtype=float)
    gx, gy = np.meshgrid(xs, ys)
    return xs, ys, np.c_[gx.ravel(), gy.ravel()]


def upsample(values, xs, ys, roi, step):
    """Bilinear upsampling of coarse samples to every ROI pixel.

    Parameters
    ----------
    values : ndarray, shape (ny * nx, 2)
        Displacement ``(dx, dy)`` at the coarse samples.

    Returns
    -------
    ndarray, float32, shape (2, y1 - y0, x1 - x0)
    """
    x0, y0, x1, y1 = roi
    coarse = values.reshape(len(ys), len(xs), 2).astype(np.float32)
    mx = (np.arange(x1 - x0, dtype=np.float32) / step)[None, :].repeat(y1 - y0, 0)
    my = (np.arange(y1 - y0, dtype=np.float32) / step)[:, None].repeat(x1 - x0, 1)
    dense = cv2.remap(coarse, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(dense.transpose(2, 0, 1))
