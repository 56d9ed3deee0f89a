"""Least-squares 2D similarity transforms between point sets (Umeyama without reflection).

A similarity is stored as a (2, 3) float matrix ``M`` acting on ``(x, y)`` columns:
``dst = pts @ M[:, :2].T + M[:, 2]``, the layout ``cv2.warpAffine`` takes.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d


def fit_similarity(src: np.ndarray, dst: np.ndarray, weights=None) -> np.ndarray:
    """Fit ``M`` minimising ``sum w_i |M(src_i) - dst_i|^2``; rows with NaN are ignored.

    Parameters
    ----------
    src, dst : (K, 2) arrays of (x, y)
    weights : (K,) array or None

    Returns
    -------
    (2, 3) array. Raises ValueError when fewer than two usable point pairs remain.
    """
    src = np.asarray(src, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(dst, dtype=np.float64).reshape(-1, 2)
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64)
    ok = np.isfinite(src).all(1) & np.isfinite(dst).all(1) & (w > 0)
    if ok.sum() < 2:
        raise ValueError("a similarity needs at least two finite point pairs")
    s, d, w = src[ok], dst[ok], w[ok] / w[ok].sum()
    ms, md = w @ s, w @ d
    a, b = s - ms, d - md
    # Complex form: d = k * s with k = scale * exp(i * angle), the closed-form least squares.
    za = a[:, 0] + 1j * a[:, 1]
    zb = b[:, 0] + 1j * b[:, 1]
    den = float(w @ (za.real**2 + za.imag**2))
    k = complex(np.sum(w * np.conj(za) * zb) / den) if den > 0 else 1.0 + 0j
    rot = np.array([[k.real, -k.imag], [k.imag, k.real]])
    return np.hstack([rot, (md - rot @ ms)[:, None]])


def apply_similarity(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a (2, 3) transform to ``(..., 2)`` points (NaN stays NaN)."""
    pts = np.asarray(pts, dtype=np.float64)
    return pts @ m[:, :2].T + m[:, 2]


def similarity_params(m: np.ndarray) -> tuple[float, float, float, float]:
    """Decompose into ``(scale, angle_rad, tx, ty)``."""
    return (
        float(np.hypot(m[0, 0], m[1, 0])),
        float(np.arctan2(m[1, 0], m[0, 0])),
        float(m[0, 2]),
        float(m[1, 2]),
    )


def similarity_from_params(scale: float, angle: float, tx: float, ty: float) -> np.ndarray:
    """Inverse of :func:`similarity_params`."""
    c, s = scale * np.cos(angle), scale * np.sin(angle)
    return np.array([[c, -s, tx], [s, c, ty]])


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The transform ``x -> a(b(x))``."""
    rot = a[:, :2] @ b[:, :2]
    return np.hstack([rot, (a[:, :2] @ b[:, 2] + a[:, 2])[:, None]])


def invert(m: np.ndarray) -> np.ndarray:
    """The inverse transform."""
    rot = np.linalg.inv(m[:, :2])
    return np.hstack([rot, (-rot @ m[:, 2])[:, None]])


def _smooth_run(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with point-symmetric padding at both ends.

    Padding by ``2 x[0] - x[i]`` keeps a linear trend linear up to the ends, so a head that
    is moving when the run starts (or at an anchor) is not pulled back towards standing still.
    """
    r = min(int(4 * sigma + 0.5), len(x) - 1)
    if r < 1:
        return x.copy()
    head = 2 * x[0] - x[1 : r + 1][::-1]
    tail = 2 * x[-1] - x[-r - 1 : -1][::-1]
    padded = np.concatenate([head, x, tail])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[r : r + len(x)]


def smooth_transforms(mats: np.ndarray, ok: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """Gaussian-smooth (T, 2, 3) similarity (or affine) matrices along time.

    Used for the forehead points, the makeup template's and the replacement source's
    alignment. Runs of consecutive valid frames (``ok``) are smoothed separately, with
    trend-preserving ends (:func:`_smooth_run`).

    A similarity's matrix entries (a, -b, tx; b, a, ty) form a linear space, so a weighted
    average of similarities is again a similarity: smoothing the entries is safe.
    """
    if sigma <= 0:
        return mats
    out = mats.copy()
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return out
    # Split into runs of consecutive valid frames so a gap (no face) is never bridged.
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    for run in np.split(idx, breaks):
        if len(run) > 1:
            out[run] = _smooth_run(mats[run], sigma)
    return out
