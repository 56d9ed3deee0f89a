"""The face's own motion between frames, used to move the TSSW prior with the face.

The prior ``Psi_{t-1}`` points at where the face was. Moving it by a similarity fitted to
noisy landmarks carries their noise into the prior (method.md measured it as worse than no
compensation), so the motion is measured from the image: Lucas-Kanade flow of corners on
the face, forward-backward checked, and a RANSAC similarity. The lattice is then *refit* to
the transported field (least squares on a dense sample grid), not resampled node by node.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from tssw.lattice import LatticeGrid


def estimate_face_motion(prev_gray, gray, box, max_corners=120, min_points=8):
    """Similarity mapping frame ``t-1`` pixels to frame ``t``, measured on the face.

    Parameters
    ----------
    prev_gray, gray : ndarray, shape (H, W), uint8
    box : (x0, y0, x1, y1)
        The face box in ``prev_gray``.

    Returns
    -------
    ndarray, shape (2, 3), or None
        ``x_t = M[:, :2] @ x_{t-1} + M[:, 2]``; None when too few corners track reliably.
    """
    if box is None:
        return None
    h, w = prev_gray.shape
    x0, y0, x1, y1 = box
    mask = np.zeros((h, w), np.uint8)
    mask[max(0, int(y0)) : min(h, int(y1) + 1), max(0, int(x0)) : min(w, int(x1) + 1)] = 255
    p0 = cv2.goodFeaturesToTrack(prev_gray, max_corners, 0.01, 4, mask=mask, blockSize=5)
    if p0 is None or len(p0) < min_points:
        return None
    lk = dict(winSize=(21, 21), maxLevel=3,
              criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))  # fmt: skip
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(prev_gray, gray, p0, None, **lk)
    pb, st2, _ = cv2.calcOpticalFlowPyrLK(gray, prev_gray, p1, None, **lk)
    fb = np.linalg.norm((pb - p0).reshape(-1, 2), axis=1)
    good = (st1.ravel() == 1) & (st2.ravel() == 1) & (fb < 0.5)
    if good.sum() < min_points:
        return None
    m, inliers = cv2.estimateAffinePartial2D(
        p0[good], p1[good], method=cv2.RANSAC, ransacReprojThreshold=1.0
    )
    if m is None or inliers is None or inliers.sum() < min_points:
        return None
    return m


@lru_cache(maxsize=8)
def _refit_operators(height, width, level, ridge=1e-6):
    """Least-squares fit operators for a tensor sample grid at half the node spacing."""
    g = LatticeGrid(height, width, level)
    step = g.spacing / 2
    xs = np.arange(0, width - 1 + 1e-9, step)
    ys = np.arange(0, height - 1 + 1e-9, step)
    by = g.axis_matrix(ys, 0).toarray()
    bx = g.axis_matrix(xs, 1).toarray()

    def pinv(b):
        return np.linalg.solve(b.T @ b + ridge * np.eye(b.shape[1]), b.T)

    return xs, ys, pinv(by), pinv(bx)


def transport_lattice(grid: LatticeGrid, psi: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """Move a ``(2, m, n)`` backward-displacement lattice with a similarity of the face.

    If the face moves by ``x_t = T(x_{t-1})``, the same edit seen in frame ``t`` has field
    ``d_t(T x) = A d_{t-1}(x)`` with ``A`` the linear part of ``T``. We sample that field on
    a grid at half the node spacing and refit the lattice to it by least squares.

    Parameters
    ----------
    grid : LatticeGrid
    psi : ndarray, shape (2, m, n)
    motion : ndarray, shape (2, 3)

    Returns
    -------
    ndarray, shape (2, m, n)
    """
    xs, ys, py, px = _refit_operators(grid.height, grid.width, grid.level)
    a = motion[:, :2]
    t = motion[:, 2]
    gx, gy = np.meshgrid(xs, ys)
    cur = np.c_[gx.ravel(), gy.ravel()]
    prev_pts = (cur - t) @ np.linalg.inv(a).T
    d = grid.evaluate(psi, prev_pts) @ a.T  # (N, 2)
    out = np.empty_like(psi)
    for c in range(2):
        f = d[:, c].reshape(len(ys), len(xs))
        out[c] = py @ f @ px.T
    return out
