"""Zero-lag smoothing of a face's landmark track in face-aligned coordinates.

Each frame's points ``Q_t`` (68 iBUG points, then any forehead points) are split into the
head's similarity ``S_t`` (fitted from the :data:`~tssw.landmarks.layout.STABLE` points to
the mean face shape) and the shape ``X_t = S_t^{-1}(Q_t)`` in face coordinates. The two are
smoothed separately with the robust local polynomial smoother of
:mod:`tssw.temporal.localpoly` (zero phase: a moving head is followed without lag), the pose
lightly and the shape more, because detector noise moves single points while real motion
moves the whole head; then ``Q_hat_t = S_hat_t(X_hat_t)``. Runs are smoothed separately
(never across a cut or a long gap: :mod:`tssw.temporal.gaps`); points of low confidence
(an occluded mouth) and short dropouts are interpolated from the neighbouring frames; frames
the user corrected by hand weigh more.

:class:`CausalSmoother` is the same split with One Euro filters, for when the future frames
are not known yet (the editor's live preview before its analysis has finished).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tssw.landmarks.filters import OneEuroFilter
from tssw.landmarks.layout import STABLE, mean_shape68
from tssw.temporal.gaps import TrackPlan, plan_track
from tssw.temporal.localpoly import smooth_track_adaptive

_STABLE = np.array(STABLE)


@dataclass(frozen=True)
class SmoothingSettings:
    """Strengths of the zero-lag smoother (chosen by ``tssw bench temporal``; README).

    Attributes
    ----------
    pose_bandwidth : float
        Widest Gaussian sigma (frames at 25 fps; scaled with the clip's rate) of the head's
        similarity smoothing; the smoother picks per frame among ``0.7 * 1.5**k`` up to it
        (:func:`~tssw.temporal.localpoly.smooth_track_adaptive`).
    shape_bandwidth : float
        The same for the shape in face coordinates.
    gamma : float
        Confidence-interval width of the bandwidth choice (larger: smoother, more lag).
    max_gap, fade : float
        Seconds: longest dropout bridged; fade length around longer gaps.
    min_confidence : float
        Points with a confidence below it are interpolated, not followed.
    edge_ratio : float
        Step preservation of the shape smoother (see :func:`smooth_track`).
    """

    pose_bandwidth: float = 4.0
    shape_bandwidth: float = 12.0
    max_gap: float = 0.3
    fade: float = 0.25
    min_confidence: float = 0.5
    gamma: float = 2.0

    def bandwidths(self, widest: float, rate: float = 1.0) -> list[float]:
        """The ladder of bandwidths up to ``widest`` (frames), scaled by the frame rate."""
        out, h = [], 0.7
        while h < widest * 0.999:
            out.append(h * rate)
            h *= 1.5
        return [*out, widest * rate]


def _similarities(points68, weights68):
    """(T, 2, 3) least-squares similarities from the mean shape's STABLE points to each
    frame's (weighted; NaN where fewer than 3 stable points are usable)."""
    ref = mean_shape68()[_STABLE]  # (S, 2)
    q = points68[:, _STABLE]  # (T, S, 2)
    w = weights68[:, _STABLE] * np.isfinite(q).all(2)
    q = np.where(np.isfinite(q), q, 0.0)
    ws = w.sum(1, keepdims=True)
    usable = (np.count_nonzero(w > 0, axis=1) >= 3) & (ws[:, 0] > 0)
    wn = w / np.where(ws > 0, ws, 1.0)
    mq = np.einsum("ts,tsc->tc", wn, q)
    mr = wn @ ref  # (T, 2)
    za = (ref[None, :, 0] - mr[:, None, 0]) + 1j * (ref[None, :, 1] - mr[:, None, 1])
    zb = (q[..., 0] - mq[:, None, 0]) + 1j * (q[..., 1] - mq[:, None, 1])
    den = np.sum(wn * np.abs(za) ** 2, axis=1)
    k = np.sum(wn * np.conj(za) * zb, axis=1) / np.where(den > 0, den, 1.0)
    rot = np.stack([np.stack([k.real, -k.imag], -1), np.stack([k.imag, k.real], -1)], 1)
    tr = mq - np.einsum("tij,tj->ti", rot, mr)
    mats = np.concatenate([rot, tr[..., None]], 2)
    mats[~usable] = np.nan
    return mats


def _apply(mats, pts):
    """Apply (T, 2, 3) transforms to (T, K, 2) points."""
    return np.einsum("tij,tkj->tki", mats[:, :, :2], pts) + mats[:, None, :, 2]


def _invert(mats):
    rot = np.linalg.inv(mats[:, :, :2])
    return np.concatenate([rot, -np.einsum("tij,tj->ti", rot, mats[:, :, 2])[..., None]], 2)


def smooth_points(
    points: np.ndarray,
    fps: float,
    *,
    confidence: np.ndarray | None = None,
    cuts=(),
    corrected: np.ndarray | None = None,
    settings: SmoothingSettings | None = None,
) -> tuple[np.ndarray, TrackPlan]:
    """Smooth a whole clip's track.

    Parameters
    ----------
    points : ndarray, shape (T, K, 2)
        ``K >= 68``: the 68 iBUG points, then extra points that move with the face
        (forehead); NaN rows or frames where unknown.
    fps : float
        Frame rate.
    confidence : ndarray, shape (T, 68) or (T,), optional
        Per-point (or per-frame) confidence in [0, 1].
    cuts : iterable of int
        Shot starts.
    corrected : ndarray, shape (T,) bool, optional
        Frames fixed by hand: they weigh 20 times more, so the track passes through them.
    settings : SmoothingSettings

    Returns
    -------
    smoothed : ndarray, shape (T, K, 2)
        NaN where the plan says there is no face (lost frames).
    plan : TrackPlan
        Runs, bridged frames and the per-frame edit weight.
    """
    s = settings or SmoothingSettings()
    pts = np.asarray(points, dtype=np.float64)
    T, K, _ = pts.shape
    has = np.isfinite(pts[:, :68]).all(axis=(1, 2))
    plan = plan_track(has, fps, cuts, s.max_gap, s.fade)
    w = np.ones((T, K))
    if confidence is not None:
        c = np.asarray(confidence, dtype=np.float64)
        c = np.repeat(c[:, None], 68, 1) if c.ndim == 1 else c
        w[:, :68] = np.where(c >= s.min_confidence, 1.0, 0.0)
    if corrected is not None:
        w[np.asarray(corrected, bool)] *= 20.0
    w[~has] = 0.0
    w[~np.isfinite(pts).all(axis=2)] = 0.0
    rate = (float(fps) if fps and fps > 0 else 25.0) / 25.0
    out = np.full_like(pts, np.nan)
    for a, b in plan.runs:
        p, ww = pts[a:b], w[a:b]
        if np.count_nonzero(ww[:, _STABLE].sum(1) > 0) < 1:
            continue
        mats = _similarities(p[:, :68], ww[:, :68])
        okm = np.isfinite(mats).all(axis=(1, 2))
        # pose: (a, b) and (tx, ty) as two 2-vectors
        pose = np.stack([mats[:, :, 0], mats[:, :, 2]], 1)  # (n, 2, 2)
        pose_s = smooth_track_adaptive(pose, s.bandwidths(s.pose_bandwidth, rate),
                                       okm[:, None].repeat(2, 1).astype(float),
                                       gamma=s.gamma, robust_iterations=0)  # fmt: skip
        if not np.isfinite(pose_s).all():
            continue
        a_, b_ = pose_s[:, 0, 0], pose_s[:, 0, 1]
        mats_s = np.stack(
            [np.stack([a_, -b_, pose_s[:, 1, 0]], 1), np.stack([b_, a_, pose_s[:, 1, 1]], 1)], 1
        )
        mats_f = np.where(okm[:, None, None], mats, mats_s)  # bridged frames: smoothed pose
        shape = _apply(_invert(mats_f), np.where(np.isfinite(p), p, 0.0))
        shape_s = smooth_track_adaptive(shape, s.bandwidths(s.shape_bandwidth, rate), ww,
                                        gamma=s.gamma)  # fmt: skip
        out[a:b] = _apply(mats_s, shape_s)
    return out, plan


class CausalSmoother:
    """Streaming face-aligned smoothing (One Euro on pose and on shape) with no look-ahead.

    Parameters
    ----------
    fps : float
    pose_cutoff, shape_cutoff : float
        One Euro minimum cut-offs (Hz) of the pose and the face-coordinate shape.
    beta : float
        One Euro speed coefficient (per unit/s of the normalised signal).

    Call with each frame's ``(K, 2)`` points in order; NaN input resets the state.
    """

    def __init__(self, fps: float, pose_cutoff: float = 1.5, shape_cutoff: float = 0.8,
                 beta: float = 0.5):  # fmt: skip
        self.fps = float(fps) if fps and fps > 0 else 25.0
        self._pose = OneEuroFilter(self.fps, pose_cutoff, beta)
        self._shape = OneEuroFilter(self.fps, shape_cutoff, beta)

    def reset(self) -> None:
        """Forget the past (a cut, a lost face)."""
        self._pose.reset()
        self._shape.reset()

    def __call__(self, points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        if not np.isfinite(pts[:68]).all():
            self.reset()
            return pts.copy()
        mats = _similarities(pts[None, :68], np.ones((1, 68)))
        if not np.isfinite(mats).all():
            self.reset()
            return pts.copy()
        shape = _apply(_invert(mats), pts[None])[0]
        scale = float(np.hypot(mats[0, 0, 0], mats[0, 1, 0]))
        # the pose filter sees translation in face units so one beta fits both signals
        pose = np.array([[mats[0, 0, 0], mats[0, 1, 0]], [mats[0, 0, 2], mats[0, 1, 2]]]) / scale
        pose_s = self._pose(pose) * scale
        shape_s = self._shape(shape)
        a_, b_ = pose_s[0]
        m = np.array([[a_, -b_, pose_s[1, 0]], [b_, a_, pose_s[1, 1]]])
        return shape_s @ m[:, :2].T + m[:, 2]
