"""Pose normalization for the modes: similarity and affine fits between point sets.

A transform is a (2, 3) float64 matrix ``A``; it maps points ``(K, 2)`` of ``(x, y)``
pixels as ``apply(A, p) = p @ A[:, :2].T + A[:, 2]`` (the layout ``cv2.warpAffine`` takes).
Rows with NaN are ignored by the fits and stay NaN when mapped.

The 68-point indices (iBUG order, 0-based) the modes use are kept here beside the fits so
that a mode reads in terms of face parts.
"""

from __future__ import annotations

import numpy as np

from tssw.landmarks.layout import STABLE

# Points that move little with expression (eye corners, nose; tssw.landmarks.layout). The
# jaw and the lips are excluded on purpose: they are what the expression mode edits.
STABLE68 = np.array(STABLE)
JAW = np.arange(0, 17)
BROWS = np.arange(17, 27)
NOSE = np.arange(27, 36)
RIGHT_EYE = np.arange(36, 42)  # the subject's right eye, on the image's left
LEFT_EYE = np.arange(42, 48)
EYES = np.arange(36, 48)
MOUTH = np.arange(48, 68)
OUTER_LIPS = np.arange(48, 60)
INNER_LIPS = np.arange(60, 68)
#: iBUG 68 -> the paper's 66: drop the two inner mouth corners.
TO66 = np.array([i for i in range(68) if i not in (60, 64)])


def apply(A: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map ``points`` (K, 2) by the (2, 3) transform ``A``; NaN rows stay NaN."""
    points = np.asarray(points, dtype=np.float64)
    return points @ A[:, :2].T + A[:, 2]


def apply_linear(A: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Map displacement vectors (K, 2) by the linear part of ``A`` (no translation)."""
    return np.asarray(vectors, dtype=np.float64) @ A[:, :2].T


def invert(A: np.ndarray) -> np.ndarray:
    """Inverse of a (2, 3) affine transform."""
    M = np.linalg.inv(A[:, :2])
    return np.hstack([M, -M @ A[:, 2:3]])


def _valid_pairs(src, dst):
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    ok = np.isfinite(src).all(axis=1) & np.isfinite(dst).all(axis=1)
    return src[ok], dst[ok]


def fit_similarity(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares similarity (rotation, uniform scale, translation) taking src to dst.

    Umeyama's closed form without reflection. ``src`` and ``dst`` are (K, 2) with the same
    row order; rows with NaN in either are ignored; at least 2 valid rows are required.

    Returns
    -------
    A : (2, 3) float64
    """
    s, d = _valid_pairs(src, dst)
    if len(s) < 2:
        raise ValueError("a similarity fit needs at least 2 valid point pairs")
    ms, md = s.mean(axis=0), d.mean(axis=0)
    s0, d0 = s - ms, d - md
    var = (s0**2).sum()
    if var <= 0:
        raise ValueError("a similarity fit needs distinct source points")
    # In complex form the best similarity is d0 ~ z * s0 with z = <s0, d0> / |s0|^2.
    a = (s0 * d0).sum() / var
    b = (s0[:, 0] * d0[:, 1] - s0[:, 1] * d0[:, 0]).sum() / var
    M = np.array([[a, -b], [b, a]])
    return np.hstack([M, (md - M @ ms)[:, None]])


def fit_rigid(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares rotation and translation (no scale) taking src (K, 2) to dst (K, 2)."""
    A = fit_similarity(src, dst)
    s = scale_of(A)
    s_valid, d_valid = _valid_pairs(src, dst)
    M = A[:, :2] / s
    return np.hstack([M, (d_valid.mean(0) - M @ s_valid.mean(0))[:, None]])


def fit_affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares affine transform taking src (K, 2) to dst (K, 2); NaN rows ignored."""
    s, d = _valid_pairs(src, dst)
    if len(s) < 3:
        raise ValueError("an affine fit needs at least 3 valid point pairs")
    X = np.hstack([s, np.ones((len(s), 1))])
    sol, *_ = np.linalg.lstsq(X, d, rcond=None)
    return sol.T.copy()


def scale_of(A: np.ndarray) -> float:
    """Uniform scale of a similarity (sqrt of the determinant of its linear part)."""
    return float(np.sqrt(abs(np.linalg.det(A[:, :2]))))


def eye_centers(points68: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centers (x, y) of the right and left eye of one 68-point shape."""
    p = np.asarray(points68, dtype=np.float64)
    return p[RIGHT_EYE].mean(axis=0), p[LEFT_EYE].mean(axis=0)


def interocular(points68: np.ndarray) -> float:
    """Distance between the eye centers, the scale unit of the normalized face frame."""
    r, left = eye_centers(points68)
    return float(np.hypot(*(left - r)))


def mouth_openness(points68: np.ndarray) -> np.ndarray:
    """Inner-lip gap over the interocular distance; (T,) for (T, 68, 2), scalar for (68, 2)."""
    p = np.asarray(points68, dtype=np.float64)
    gap = np.linalg.norm(p[..., [61, 62, 63], :] - p[..., [67, 66, 65], :], axis=-1).mean(-1)
    return gap / _iod(p)


def eye_openness(points68: np.ndarray) -> np.ndarray:
    """Mean eyelid gap over the interocular distance; (T,) or scalar like mouth_openness."""
    p = np.asarray(points68, dtype=np.float64)
    up = p[..., [37, 38, 43, 44], :]
    lo = p[..., [41, 40, 47, 46], :]
    return np.linalg.norm(up - lo, axis=-1).mean(-1) / _iod(p)


def _iod(p: np.ndarray) -> np.ndarray:
    r = p[..., RIGHT_EYE, :].mean(axis=-2)
    left = p[..., LEFT_EYE, :].mean(axis=-2)
    return np.linalg.norm(left - r, axis=-1)
