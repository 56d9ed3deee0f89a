"""Temporal coherence of a clip's face track: smoothing, gaps, fades (and shots, identity).

The render, the batch and the editor's preview do not warp with the raw detector output:
:func:`prepare_track` turns a clip's landmark sequence into the points the modes see
(zero-lag, face-aligned smoothing: :mod:`tssw.temporal.smooth`) and a per-frame edit
strength that bridges short dropouts and fades the edit around longer ones
(:mod:`tssw.temporal.gaps`).

The tracker's side: :mod:`tssw.temporal.shots` finds shot cuts (colour histograms) and
:mod:`tssw.temporal.identity` says who a face is (dlib's 128-D descriptor), so a track is
kept on its person through losses and never taken over by another face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tssw.temporal.gaps import TrackPlan, plan_track
from tssw.temporal.identity import SAME_PERSON, Gallery, distance, face_descriptor
from tssw.temporal.localpoly import smooth_track
from tssw.temporal.shots import ShotDetector, detect_cuts
from tssw.temporal.smooth import CausalSmoother, SmoothingSettings, smooth_points

__all__ = [
    "SAME_PERSON",
    "CausalSmoother",
    "Gallery",
    "PreparedTrack",
    "ShotDetector",
    "SmoothingSettings",
    "TrackPlan",
    "detect_cuts",
    "distance",
    "face_descriptor",
    "plan_track",
    "prepare_track",
    "smooth_points",
    "smooth_track",
]


@dataclass
class PreparedTrack:
    """A clip's track ready for the modes.

    Attributes
    ----------
    points : (T, 68, 2) float64, NaN where the face is lost.
    forehead : (T, F, 2) float64 or None.
    weight : (T,) float64 edit strength in [0, 1].
    plan : TrackPlan
    report : dict of counts (detected, bridged, faded, lost, runs, cuts).
    """

    points: np.ndarray
    forehead: np.ndarray | None
    weight: np.ndarray
    plan: TrackPlan
    report: dict


def _confidence(seq) -> np.ndarray:
    """Per-point confidence (T, 68): the tracker's per-region values when present."""
    pc = getattr(seq, "point_confidence", None)
    if pc is not None and np.shape(pc) == seq.points.shape[:2]:
        return np.asarray(pc, dtype=np.float64)
    # only a per-frame value: soft weights, never a hard drop of a whole frame
    c = np.clip(np.asarray(seq.confidence, dtype=np.float64), 0.0, 1.0)
    return np.repeat(np.maximum(c, 0.6)[:, None], 68, 1)


def prepare_track(seq, fps: float, *, smooth: bool = True,
                  settings: SmoothingSettings | None = None) -> PreparedTrack:  # fmt: skip
    """Smooth (or not), bridge and fade a :class:`~tssw.landmarks.LandmarkSequence`.

    Parameters
    ----------
    seq : LandmarkSequence
        ``points`` (T, 68, 2), ``forehead`` (T, 7, 2), ``confidence``, ``corrected`` and,
        when the tracker gave them, ``point_confidence`` (T, 68) and ``cuts``.
    fps : float
    smooth : bool
        False keeps the detector's points (the research methods) but still plans fades.
    settings : SmoothingSettings
    """
    points = np.asarray(seq.points, dtype=np.float64)
    fh = getattr(seq, "forehead", None)
    has_fh = fh is not None and np.isfinite(fh).any()
    cuts = list(getattr(seq, "cuts", None) or [])
    s = settings or SmoothingSettings()
    has = np.isfinite(points).all(axis=(1, 2))
    if not smooth:
        plan = plan_track(has, fps, cuts, max_gap=0.0, fade=s.fade)
        plan.bridged[:] = False
        return PreparedTrack(points.copy(), fh.copy() if has_fh else None, plan.weight, plan,
                             plan.report(has))  # fmt: skip
    conf = _confidence(seq)
    out, plan = smooth_points(points, fps, confidence=conf, cuts=cuts,
                              corrected=getattr(seq, "corrected", None), settings=s)  # fmt: skip
    # a point the smoother could not support anywhere in its run keeps the detector's value
    hole = ~np.isfinite(out) & np.isfinite(points)
    out[hole] = points[hole]
    f = _forehead(seq, fh, points, out) if has_fh else None
    return PreparedTrack(out, f, plan.weight, plan, plan.report(has))


def _forehead(seq, forehead, raw68, smooth68):
    """Forehead points for the smoothed track.

    The forehead rows are never detected: they are placed on anchor frames (by hand or from
    the pose) and carried by the head's similarity (:mod:`tssw.landmarks.forehead`). With
    the anchors known they are carried again, from the same anchor points, by the smoothed
    track's similarity; an anchor keeps its points exactly. Without anchors
    (:func:`_follow`) the given rows are moved from the raw head to the smoothed one, which
    lets the raw pose's noise in.
    """
    from tssw.landmarks.forehead import propagate_forehead

    ok = np.isfinite(smooth68).all(axis=(1, 2))
    anchors = {int(k): forehead[int(k)] for k in getattr(seq, "forehead_anchors", None) or []
               if 0 <= int(k) < len(ok) and ok[int(k)] and np.isfinite(forehead[int(k)]).all()}  # fmt: skip
    if not anchors:
        return _follow(forehead, raw68, smooth68)
    out = propagate_forehead(np.where(ok[:, None, None], smooth68, np.nan), anchors, smooth=0.0)
    # frames before the first usable anchor, or owned by a dropped one, keep the given rows
    miss = ~np.isfinite(out).all(axis=(1, 2)) & ok
    if miss.any():
        out[miss] = _follow(forehead, raw68, smooth68)[miss]
    return out


def _follow(forehead, raw68, smooth68):
    """Forehead points moved with the smoothed head: ``S_hat_t(S_t^-1(F_t))``.

    The forehead rows are placed by hand or from the head's pose (never detected), so their
    shape in face coordinates is kept as given (a hand-placed set stays where the user put
    it relative to the face) and only the head's motion is replaced by the smoothed one.
    """
    from tssw.temporal.smooth import _apply, _invert, _similarities

    n = len(raw68)
    w = np.ones((n, 68))
    raw_m = _similarities(raw68, w)
    sm_m = _similarities(np.where(np.isfinite(smooth68), smooth68, np.nan), w)
    ok = np.isfinite(raw_m).all(axis=(1, 2)) & np.isfinite(sm_m).all(axis=(1, 2))
    out = np.array(forehead, dtype=np.float64)
    if ok.any():
        moved = _apply(sm_m[ok], _apply(_invert(raw_m[ok]), out[ok]))
        out[ok] = moved
    return out
