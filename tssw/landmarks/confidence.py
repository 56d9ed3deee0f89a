"""The tracker's confidence measure, in [0, 1], from shape and appearance.

dlib's shape predictor always returns a face-like shape, even on a blank wall, so shape
plausibility alone cannot tell that the face has gone; and the HOG detector misses faces
turned far from frontal, so appearance alone would drop good fits. The confidence is the
product of the two:

- **plausibility** ``p``: align the reference mean shape to the fitted points with a
  least-squares similarity and take the RMS residual ``r`` divided by the outer-eye-corner
  distance. On the 2,496 hand-annotated 300-W faces ``r`` has median 0.10, 95th percentile
  0.22 and 99th 0.28, so ``p = 1`` for ``r <= 0.22`` and falls linearly to 0 at ``r = 0.45``.
- **appearance** ``a``: the best HOG face score in the neighbourhood of the fitted box
  (:meth:`DlibDetector.face_score`), mapped by a logistic ``1 / (1 + exp(-3 (s + 0.5)))``:
  about 0.2 at score -1 (the floor: nothing face-like), 0.8 at dlib's detection threshold 0
  and 0.99 at a clear frontal face (s >= 1).
"""

from __future__ import annotations

import numpy as np

from tssw.landmarks.layout import mean_shape68
from tssw.landmarks.similarity import apply_similarity, fit_similarity

R_GOOD = 0.22
R_BAD = 0.45
SCORE_FLOOR = -1.0

_MEAN = mean_shape68()


def shape_residual(points: np.ndarray) -> float:
    """RMS distance, in outer-eye-corner units, of the points to the aligned mean shape."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (68, 2) or not np.isfinite(pts).all():
        return float("inf")
    io = np.linalg.norm(pts[45] - pts[36])
    if io < 1e-6:
        return float("inf")
    m = fit_similarity(_MEAN, pts)
    res = apply_similarity(m, _MEAN) - pts
    return float(np.sqrt((res**2).sum(axis=1).mean()) / io)


def shape_plausibility(points: np.ndarray) -> float:
    """``p`` in [0, 1]: 1 for a face-like shape, 0 for a broken fit (see module doc)."""
    r = shape_residual(points)
    return float(np.clip((R_BAD - r) / (R_BAD - R_GOOD), 0.0, 1.0))


def appearance(score: float) -> float:
    """``a`` in (0, 1) from a HOG score (see module doc)."""
    return float(1.0 / (1.0 + np.exp(-3.0 * (score + 0.5))))


def combine(plausibility: float, score: float) -> float:
    """The tracker's confidence: ``p * a``; 0 when no face-like window was found at all."""
    if score <= SCORE_FLOOR:
        return 0.0
    return float(plausibility * appearance(score))
