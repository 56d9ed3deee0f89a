"""Seven forehead points: placed from the 68 landmarks, moved with the face, re-placeable.

The 68-point models stop at the brows; warps that must keep the forehead still (or move it,
e.g. face replacement) need points there. :func:`place_forehead` puts 7 points between the
brows' outer ends, above the brow line along the face's up direction, up to an estimated
hairline. :func:`propagate_forehead` carries placed points through a sequence, either as
the paper does (add the displacement of the point between the eyebrows, the midpoint of 21
and 22) or, by default, with the similarity transform of the ``STABLE`` landmarks (eye
corners and nose), smoothed over time, which also follows head rotation and scaling.
Any frame can be re-placed by hand ("anchors"): later frames follow the newest anchor.

Points are (x, y) pixels; forehead arrays are (7, 2), or (T, 7, 2) for a sequence, ordered
from the subject's right (image left) to left.
"""

from __future__ import annotations

import numpy as np

from tssw.errors import LandmarkError
from tssw.landmarks.layout import BROW_INNER, BROWS, STABLE, mean_shape68
from tssw.landmarks.similarity import (
    apply_similarity,
    compose,
    fit_similarity,
    invert,
    smooth_transforms,
)

N_FOREHEAD = 7

_MEAN = mean_shape68()


def place_forehead(points68: np.ndarray, height: float = 0.7) -> np.ndarray:
    """Automatic forehead points for one face.

    Parameters
    ----------
    points68 : (68, 2) array
    height : float
        Height above the brows as a fraction of the brow-to-nose-base distance. Faces are
        roughly in thirds (hairline-brow, brow-nose base, nose base-chin), so 1.0 reaches
        the hairline of an average face; 0.8 stays on skin for most.

    Returns
    -------
    (7, 2) array: evenly spaced across the brows' span, lower at the sides (the forehead is
    rounded), NaN if the face's points are missing.
    """
    pts = np.asarray(points68, dtype=np.float64)
    if pts.shape != (68, 2):
        raise ValueError(f"points68 must be (68, 2), got {pts.shape}")
    if not np.isfinite(pts[list(STABLE) + list(BROWS) + [33]]).all():
        return np.full((N_FOREHEAD, 2), np.nan)
    # Work in the mean shape's upright frame (eyes level, unit eye distance, y down).
    to_std = fit_similarity(pts[list(STABLE)], _MEAN[list(STABLE)])
    std = apply_similarity(to_std, pts)
    brows = std[list(BROWS)]
    order = np.argsort(brows[:, 0])
    bx, by = brows[order, 0], brows[order, 1]
    mid = 0.5 * (std[BROW_INNER[0]] + std[BROW_INNER[1]])
    h = height * max(std[33, 1] - mid[1], 0.1)
    xs = np.linspace(bx[0], bx[-1], N_FOREHEAD)
    half = 0.5 * (bx[-1] - bx[0])
    u = (xs - 0.5 * (bx[0] + bx[-1])) / max(half, 1e-9)
    # Brow line under each point, then up by h on the middle, less towards the temples.
    ys = np.interp(xs, bx, by) - h * np.sqrt(1.0 - 0.55 * u**2)
    return apply_similarity(invert(to_std), np.stack([xs, ys], axis=1))


def _brow_mid(points: np.ndarray) -> np.ndarray:
    return 0.5 * (points[..., BROW_INNER[0], :] + points[..., BROW_INNER[1], :])


def propagate_forehead(
    points: np.ndarray,
    anchors: dict[int, np.ndarray],
    method: str = "similarity",
    smooth: float = 1.5,
) -> np.ndarray:
    """Forehead points for every frame from hand- or auto-placed anchors.

    Parameters
    ----------
    points : (T, 68, 2) array, NaN rows for frames without a face
    anchors : {frame index: (7, 2) forehead points}
        At least one. Frame t follows the latest anchor at or before t (frames before the
        first anchor follow the first one); an anchor frame keeps its points exactly.
    method : {"similarity", "brow"}
        "similarity" (default): move the anchor's points by the motion of the head pose
        from the anchor frame to frame t, the pose being the least-squares similarity from
        the mean shape's STABLE points to the frame's, smoothed over time with a Gaussian
        of ``smooth`` frames (0 = raw) within runs of frames with a face.
        "brow": the paper's rule, add the displacement of the midpoint of points 21
        and 22 (no smoothing).

    Returns
    -------
    (T, 7, 2) array, NaN where the frame has no face.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[1:] != (68, 2):
        raise ValueError(f"points must be (T, 68, 2), got {pts.shape}")
    if method not in ("similarity", "brow"):
        raise ValueError(f"method must be 'similarity' or 'brow', got {method!r}")
    if not anchors:
        raise ValueError("propagate_forehead needs at least one anchor frame")
    t_len = len(pts)
    keys = sorted(int(k) for k in anchors)
    for k in keys:
        if not 0 <= k < t_len:
            raise ValueError(f"anchor frame {k} is outside 0..{t_len - 1}")
        if not np.isfinite(pts[k][list(STABLE) + list(BROW_INNER)]).all():
            raise LandmarkError(f"anchor frame {k} has no face landmarks to attach to")
    owner = np.searchsorted(keys, np.arange(t_len), side="right") - 1
    owner = np.asarray(keys)[np.maximum(owner, 0)]
    ok = np.isfinite(pts[:, list(STABLE) + list(BROW_INNER)]).all(axis=(1, 2))
    out = np.full((t_len, N_FOREHEAD, 2), np.nan)
    if method == "similarity":
        # Pose of each frame as the similarity from the mean shape (centred at 0, so the
        # translation is the face centre), smoothed once over the whole clip within runs
        # of frames with a face: adding an anchor later never changes earlier frames.
        mats = np.zeros((t_len, 2, 3))
        for t in np.flatnonzero(ok):
            mats[t] = fit_similarity(_MEAN[list(STABLE)], pts[t][list(STABLE)])
        mats = smooth_transforms(mats, ok, smooth)
    for k in keys:
        frames = np.flatnonzero((owner == k) & ok)
        f_k = np.asarray(anchors[k], dtype=np.float64).reshape(N_FOREHEAD, 2)
        if method == "brow":
            shift = _brow_mid(pts[frames]) - _brow_mid(pts[k])
            out[frames] = f_k[None] + shift[:, None, :]
            continue
        back = invert(mats[k])
        for t in frames:
            out[t] = apply_similarity(compose(mats[t], back), f_k)
        out[k] = f_k  # an anchor is where the user put it, smoothing or not
    return out


def auto_forehead(points: np.ndarray, method: str = "similarity", height: float = 0.7):
    """Place on the first frame with a face and propagate: (T, 68, 2) -> (T, 7, 2)."""
    pts = np.asarray(points, dtype=np.float64)
    ok = np.flatnonzero(np.isfinite(pts[:, list(STABLE) + list(BROW_INNER)]).all(axis=(1, 2)))
    if len(ok) == 0:
        return np.full((len(pts), N_FOREHEAD, 2), np.nan)
    first = int(ok[0])
    return propagate_forehead(pts, {first: place_forehead(pts[first], height)}, method)
