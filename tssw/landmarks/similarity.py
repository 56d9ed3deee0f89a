"""Least-squares 2D similarity transforms between point sets (Umeyama without reflection).

A similarity is stored as a (2, 3) float matrix ``M`` acting on ``(x, y)`` columns:
``dst = pts @ M[:, :2].T + M[:, 2]``, the layout ``cv2.warpAffine`` takes.
"""

from __future__ import annotations

import numpy as np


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
