"""Re-track forward from hand-corrected landmarks (the editor's landmark drag).

:func:`follow_from` is :meth:`tssw.landmarks.tracker.FaceTracker.follow`'s body: dlib's
predictor fits from a box only, so a correction rides along as an offset from the
predictor's own fit, turned and scaled with the head, until the fit degrades.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

import numpy as np

from tssw.errors import Cancelled
from tssw.landmarks.detector import to_gray
from tssw.landmarks.similarity import fit_similarity
from tssw.landmarks.tracker import FaceTracker, TrackResult, _anchor, _Track


def follow_from(
    tracker: FaceTracker,
    frames: Iterable[np.ndarray],
    points: np.ndarray,
    progress: Callable[[int, int | None], None] | None = None,
    cancel=None,
    total: int | None = None,
) -> Iterator[TrackResult]:
    """Re-track forward from hand-corrected points (see :meth:`FaceTracker.follow`)."""
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        return
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (68, 2) or not np.isfinite(pts).all():
        raise ValueError(f"points must be a finite (68, 2) array, got shape {pts.shape}")
    gray = to_gray(first)
    c, r = _anchor(pts)
    # The box the predictor expects, tied to the STABLE points: from the detection that
    # matches the corrected face on its own frame, else the typical detector box.
    box_rel = _TYPICAL_BOX_REL
    for face in tracker.detector.detect(gray)[: tracker.max_faces]:
        fc, fr = _anchor(face.points)
        if np.linalg.norm(fc - c) < 0.5 * r and 0.7 < fr / r < 1.4:
            box_rel = (np.asarray(face.bbox, dtype=np.float64) - np.r_[fc, fc]) / fr
            break
    tr = _Track.__new__(_Track)
    tr.id, tr.box_rel, tr.points, tr.confidence = tracker.track_id, box_rel, pts, 1.0
    tr.center, tr.detected, tr.last_box = c, False, None
    # dlib's predictor fits from the box alone, not from a starting shape, so a correction
    # cannot be fed in: it is carried as the offset from the predictor's own fit on frame
    # k, turned and scaled with the head (the similarity from that fit to each later fit).
    tracker._follow(gray, tr)
    base = tr.points.copy()
    offset = pts - base
    tr.points = pts
    for index, frame in enumerate(frames, start=1):
        if cancel is not None and cancel.is_set():
            raise Cancelled("landmark re-tracking was cancelled")
        tracker._follow(to_gray(frame), tr)
        if tr.confidence < tracker.min_confidence:
            return  # the fit degraded: the frames from here keep their own landmarks
        fit = tr.points.copy()
        m = fit_similarity(base, fit)
        tr.points = fit + offset @ m[:, :2].T
        out = tr.points.copy()
        yield TrackResult(index, out, tr.confidence, tr.id, False, {tr.id: out})
        if progress is not None:
            progress(index, total)


# The detector's box relative to the STABLE anchor (centre, RMS radius), measured on the
# bundled sample's frontal face: used when no detection matches the corrected face.
_TYPICAL_BOX_REL = np.array([-2.5, -2.1, 2.45, 2.9])
