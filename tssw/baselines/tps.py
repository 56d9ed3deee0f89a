"""Thin-plate spline warping (Bookstein 1989), per frame.

Each displacement component is ``f(x) = a0 + a1 x + a2 y + sum_i w_i U(|x - p_i|)`` with
``U(r) = r^2 log r``, interpolating the values at the controls. The affine part grows
without bound away from the controls, so the background is held by the zero-valued anchor
ring the warper adds around the face.
"""

from __future__ import annotations

import numpy as np

from tssw.baselines._grid import coarse_points, upsample


def _kernel(r2):
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 0.5 * r2 * np.log(r2)
    return np.where(r2 > 0, k, 0.0)


class ThinPlateSpline:
    """A fitted 2-D thin-plate spline from ``points`` to ``values``.

    Parameters
    ----------
    points : ndarray, shape (K, 2)
        ``(x, y)`` control positions.
    values : ndarray, shape (K, C)
    smoothing : float
        Ridge added to the kernel (0 interpolates exactly).
    """

    def __init__(self, points, values, smoothing=1e-6):
        pts = np.asarray(points, float)
        self.center = pts.mean(0)
        self.scale = max(np.ptp(pts, axis=0).max(), 1.0)
        x = (pts - self.center) / self.scale
        k = len(x)
        d2 = np.sum((x[:, None] - x[None]) ** 2, axis=-1)
        a = np.zeros((k + 3, k + 3))
        a[:k, :k] = _kernel(d2) + smoothing * np.eye(k)
        a[:k, k:] = np.c_[np.ones(k), x]
        a[k:, :k] = a[:k, k:].T
        rhs = np.zeros((k + 3, np.asarray(values).shape[1]))
        rhs[:k] = values
        self.coef = np.linalg.lstsq(a, rhs, rcond=None)[0]
        self.controls = x

    def __call__(self, points):
        """Values at ``points`` (N, 2) -> (N, C)."""
        x = (np.asarray(points, float) - self.center) / self.scale
        out = np.empty((len(x), self.coef.shape[1]))
        chunk = 200_000 // max(len(self.controls), 1) + 1
        k = len(self.controls)
        for s in range(0, len(x), chunk):
            xx = x[s : s + chunk]
            d2 = np.sum((xx[:, None] - self.controls[None]) ** 2, axis=-1)
            out[s : s + chunk] = (
                _kernel(d2) @ self.coef[:k] + self.coef[k] + xx @ self.coef[k + 1 :]
            )
        return out


def tps_field(points, values, roi, step=4):
    """Backward displacement over a ROI from a TPS through ``values`` at ``points``.

    Returns
    -------
    ndarray, float32, shape (2, y1 - y0, x1 - x0)
    """
    xs, ys, v = coarse_points(roi, step)
    return upsample(ThinPlateSpline(points, values)(v), xs, ys, roi, step)
