"""Retime a source clip to a target clip's expressions (for face replacement).

The paper uses robust canonical time warping; we use **dynamic time warping** (DTW) on
pose-normalized expression features: each frame's mouth and eye points in the eye frame
(:func:`tssw.modes.beauty_set.normalize`), minus the clip's own median shape, so two
different people's features compare their expressions rather than their faces. DTW's path
is monotone, so the retimed source is read forwards only (streaming).
"""

from __future__ import annotations

import numpy as np

from tssw.modes import beauty_set, pose

_FEATURE_POINTS = np.concatenate([pose.MOUTH, pose.EYES])


def expression_features(points: np.ndarray) -> np.ndarray:
    """Per-frame expression features (T, 64); NaN rows for frames without a face."""
    pts = np.asarray(points, dtype=np.float64)
    ok = np.isfinite(pts).all(axis=(1, 2))
    feats = np.full((len(pts), 2 * len(_FEATURE_POINTS)), np.nan)
    if ok.any():
        norm = beauty_set.normalize(pts[ok])[:, _FEATURE_POINTS].reshape(ok.sum(), -1)
        feats[ok] = norm - np.median(norm, axis=0)
    return feats


def dtw_path(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dynamic time warping between feature sequences a (n, F) and b (m, F).

    Euclidean frame cost, steps (1, 0), (0, 1), (1, 1). The cumulative cost is filled one
    anti-diagonal at a time (vectorized), so a few thousand frames take well under a second.

    Returns
    -------
    (L, 2) int array of index pairs ``(i, j)`` from (0, 0) to (n - 1, m - 1), monotone.
    """
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        raise ValueError("time warping needs two non-empty sequences")
    cost = np.sqrt(
        np.maximum((a**2).sum(1)[:, None] + (b**2).sum(1)[None, :] - 2 * a @ b.T, 0)
    ).astype(np.float32)
    D = np.full((n + 1, m + 1), np.inf, dtype=np.float32)
    D[0, 0] = 0.0
    for d in range(2, n + m + 1):  # i + j == d in 1-based cumulative indices
        i = np.arange(max(1, d - m), min(n, d - 1) + 1)
        j = d - i
        best = np.minimum(np.minimum(D[i - 1, j - 1], D[i - 1, j]), D[i, j - 1])
        D[i, j] = cost[i - 1, j - 1] + best
    # Backtrack from the end, preferring the diagonal on ties.
    i, j = n, m
    path = [(n - 1, m - 1)]
    while i > 1 or j > 1:
        steps = ((D[i - 1, j - 1], i - 1, j - 1), (D[i - 1, j], i - 1, j), (D[i, j - 1], i, j - 1))
        _, i, j = min(steps, key=lambda s: s[0])
        path.append((i - 1, j - 1))
    return np.array(path[::-1])


def retime(source_points: np.ndarray, target_points: np.ndarray, offset: int | None = None):
    """Source frame index for every target frame, (T_target,) int.

    Parameters
    ----------
    source_points, target_points : (T, 68, 2) with NaN rows for missing faces.
    offset : None for DTW, else a fixed shift: target frame t shows source frame t + offset.

    Raises
    ------
    ValueError
        No face in the source; or, with an offset, the shifted range falls outside the source
        (a source shorter than the target is refused rather than looped or frozen).
    """
    src_ok = np.isfinite(source_points).all(axis=(1, 2))
    tgt_ok = np.isfinite(target_points).all(axis=(1, 2))
    if not src_ok.any():
        raise ValueError("the source clip has no frame with a face")
    T, S = len(target_points), len(source_points)
    if offset is not None:
        s = np.arange(T) + int(offset)
        need = s[tgt_ok] if tgt_ok.any() else s
        if need.min() < 0 or need.max() >= S:
            raise ValueError(
                f"with offset {offset} the target's frames {need.min() - offset}.."
                f"{need.max() - offset} need source frames {need.min()}..{need.max()}, "
                f"but the source has frames 0..{S - 1}"
            )
        return np.clip(s, 0, S - 1)
    if not tgt_ok.any():
        return np.full(T, int(np.flatnonzero(src_ok)[0]))
    si, ti = np.flatnonzero(src_ok), np.flatnonzero(tgt_ok)
    path = dtw_path(expression_features(source_points)[si], expression_features(target_points)[ti])
    # Each target face frame takes the first source frame the path pairs with it (monotone).
    first = np.full(len(ti), -1)
    for i, j in path[::-1]:
        first[j] = i
    matched = si[first]
    # Frames without a face in the target borrow the nearest matched frame (they are not
    # edited, but keep the source's reading position monotone).
    return matched[np.clip(np.searchsorted(ti, np.arange(T)), 0, len(ti) - 1)]
