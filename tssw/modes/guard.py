"""Guard rails against folding warps: limit targets whose field would tear the face.

The warper maps every output pixel ``p`` back to ``p + f(p)`` in the warped image, with
``f(P) ~ S - P`` at the targets ``P`` (``S``: the warped image's points; for the geometric
modes the frame's own landmarks ``Q``) and ``f = 0`` on the ring around the face
(:func:`tssw.region.face_region`). The map folds where its Jacobian determinant
``det(I + grad f)`` is <= 0 (neighbouring landmarks crossing), and smears where it is near 0.

:class:`FoldGuard` scales the displacement back, ``P_s = S + s (P - S)`` with the largest
``s`` in ``[0, 1]`` that passes two checks:

1. *Triangles*: on the Delaunay triangulation of ``S`` and the ring, the area of every
   well-shaped triangle under ``P_s`` stays within ``[TRI_MIN, 1 / TRI_MIN]`` of its area
   under ``S`` (neighbouring landmarks never cross; solved exactly, the area is quadratic
   in ``s``).
2. *Field*: the frame's MBA field (the surface the warper starts a shot from, at the
   warper's default lattice level) sampled every few pixels has a minimum Jacobian
   determinant above ``DENSE_MIN`` (a margin over the 0.2 the modes promise, because the
   temporal TSSW field is close to but not exactly MBA's).

For the geometric modes the scale is also *temporally coherent*: the guard computes every
frame's own limit ``s_t`` (above) and applies its erosion over ``+-r`` frames followed by a
mean over ``+-r`` (``r`` = :data:`COHERENT_S` seconds), which is never above any frame's own
limit and changes smoothly. A per-frame decision flipped with the detector's noise: on a
photo animated with known motion it limited a beauty edit in 58-83 of 120 frames by
39-100% (the true points: a constant 92%), so the edit's strength flickered.

``report()`` says how many frames were limited, by how much, and the smallest determinant
seen, for the render stats. Arrays are ``(K, 2)`` float64 ``(x, y)`` pixels of the mode's
``(68 + F)`` rows; only the rows the warper gets (:func:`tssw.modes.base.warp_rows`) are
checked, the others scale with them.
"""

from __future__ import annotations

import numpy as np

from tssw.modes.guard_field import LEVEL, field_min_det, jacobian_det, mba_levels
from tssw.modes.guard_triangles import (
    SLIVER,
    TRI_MIN,
    checked_triangles,
    clip_triangles,
    max_gradient,
    triangle_limit,
)
from tssw.region import face_region

__all__ = [
    "DENSE_MIN", "LEVEL", "MIN_DET", "SLIVER", "TRI_MIN", "FoldGuard", "clip_triangles",
    "field_min_det", "jacobian_det", "max_gradient", "mba_levels", "transfer_region",
    "triangle_limit",
]  # fmt: skip

#: The determinant every mode promises for its field (the README's target).
MIN_DET = 0.2
#: The MBA field's bound (check 2; check 1's is guard_triangles.TRI_MIN).
DENSE_MIN = 0.35
#: Transfer modes, FoldGuard.scale only: the hull checked is the targets' shrunk by this.
FACE_SHRINK = 0.85
#: Transfer modes: the composited face's outline checked is grown by this about its centre.
FACE_GROW = 0.04
#: Transfer modes: at most this many rounds of letting the points near a fold give way.
LOCAL_STEPS = 4
#: Transfer modes: rows that give way last (brows, eye corners, lips: where makeup must
#: land). The eyelids are not among them: a template's eye more open than the frame's is the
#: commonest fold, and the eye itself is never transferred.
FIXED_ROWS = np.arange(17, 27).tolist() + [36, 39, 42, 45] + np.arange(48, 68).tolist()
# Fast path: where the displacement's piecewise-linear gradient over the (well-shaped)
# triangles of the points and the ring stays below this spectral norm, the smooth field's
# determinant stays far above DENSE_MIN ((1 - 0.2)^2 = 0.64 for the PL map), so the dense
# check is skipped. Gentle edits (most frames) then cost a triangulation, not an MBA.
FAST_GRADIENT = 0.2
#: Half-width in seconds of the geometric modes' temporal erosion and mean of the scale.
COHERENT_S = 0.25


def erode_then_mean(t: int, r: int, n: int, value):
    """The mean over the frames ``u`` of ``[t - r, t + r]`` of the minimum of ``value(v)``
    over ``[u - r, u + r]`` (frames ``0 .. n - 1``; ``value(u)``: a scale, an array of
    per-row scales, or None for a frame that takes no part, e.g. without a face).

    ``t`` lies in the erosion window of every frame of the mean, so the result is at most
    ``value(t)`` (element-wise) and changes smoothly from frame to frame. ``value`` is called
    several times per frame: it should be cached.
    """

    def values(a, b):
        out = (value(u) for u in range(max(a, 0), min(b, n - 1) + 1))
        return [x for x in out if x is not None]

    around = [u for u in range(max(t - r, 0), min(t + r, n - 1) + 1) if value(u) is not None]
    return np.mean([np.min(values(u - r, u + r), axis=0) for u in around], axis=0)


def transfer_region(P: np.ndarray, grow: float = FACE_GROW) -> np.ndarray:
    """Outline (M, 2) of the face a transfer mode composites, from its (68 + F, 2) targets:
    the jaw and the forehead rows (or the lifted brows, :func:`blending.face_outline`),
    grown by ``grow`` about its centre (the composite's mask follows the raw landmarks, a
    pixel or two off the smoothed ones, and the check samples every few pixels)."""
    from tssw.modes.blending import face_outline

    forehead = P[68:75] if len(P) >= 75 else None
    out = face_outline(P[:68], forehead)
    out = out[np.isfinite(out).all(axis=1)]
    c = out.mean(axis=0)
    return c + (1.0 + grow) * (out - c)


class FoldGuard:
    """Per-frame limiter of a mode's targets, with a report of what it did.

    Call ``reset(clip, edit)`` in the mode's ``prepare`` and ``limit(t, S, P)`` in its
    ``targets``; frames are cached, so the editor's repeated calls cost nothing. ``edit``
    (geometric modes) is the mode's unguarded ``(t, Q) -> P``: with it the guard can look
    at the neighbouring frames and make its scale temporally coherent.
    """

    def __init__(self, tri_min: float = TRI_MIN, dense_min: float = DENSE_MIN, face_only=False):
        self.tri_min, self.dense_min = tri_min, dense_min
        # Transfer modes (makeup, replacement) show the warped image only inside the face:
        # there only the field inside that face (transfer_region) is checked, and no
        # triangle check.
        self.face_only = bool(face_only)
        self.size = None
        self.clip = self.edit = None
        self.scales: dict[int, tuple[float, float]] = {}
        self.raw: dict[int, tuple[float, float]] = {}
        self._weights: dict[int, np.ndarray] = {}

    def reset(self, clip, edit=None) -> None:
        """Start on ``clip``; ``edit(t, Q) -> P`` enables the temporally coherent scale."""
        self.size = clip.size
        self.scales, self.raw, self._weights = {}, {}, {}
        self.clip, self.edit = (clip, edit) if edit is not None and not self.face_only else (
            None, None)  # fmt: skip
        self._tri = None
        if self.clip is not None:
            from tssw.modes.base import warp_rows

            self.radius = max(1, int(round(COHERENT_S * float(clip.fps))))
            self._has = clip.has_face()
            n = clip.points.shape[1] + (0 if clip.forehead is None else clip.forehead.shape[1])
            self._tri = clip_triangles(clip, warp_rows(n))

    def _scale_rows(self, S, P, ok):
        """The frame's own limit on its finite rows (the clip's triangles when all are)."""
        tri = self._tri if ok.all() else None
        return self.scale(S[ok], P[ok], tri)

    def scale(self, S: np.ndarray, P: np.ndarray, tri=None) -> tuple[float, float]:
        """(s, estimated minimum determinant) for finite (K, 2) ``S`` and ``P``; ``tri``:
        the triangles checked (:func:`triangle_limit`)."""
        if not np.abs(P - S).max() > 1e-3:
            return 1.0, 1.0
        H, W = self.size
        within = None
        if self.face_only:  # the face without its feathered rim (the composite's seam)
            c = P.mean(axis=0)
            within = c + FACE_SHRINK * (P - c)
        s = 1.0
        if not self.face_only:
            ring = face_region(np.vstack([S, P]), H, W, LEVEL).ring
            checked = checked_triangles(np.vstack([S, ring]), len(S), tri)  # one Delaunay for both
            g = max_gradient(S, P, ring, checked=checked)
            if g < FAST_GRADIENT:
                return 1.0, (1.0 - g) ** 2
            s = triangle_limit(S, P, ring, self.tri_min, checked=checked)
        det = field_min_det(S, S + s * (P - S), self.size, within=within)
        # det(s) = 1 + s tr(grad f) + s^2 det(grad f) is close to linear in s: secant steps
        # from (0, 1) aim a little above the bound, then halve if that still fails.
        aim = self.dense_min + 0.03
        for _ in range(6):
            if det >= self.dense_min or s <= 1e-3:
                break
            s = s * min(max((1.0 - aim) / max(1.0 - det, 1e-6), 0.1), 0.9)
            det = field_min_det(S, S + s * (P - S), self.size, within=within)
        if det < self.dense_min:
            s, det = 0.0, 1.0
        return s, det

    def local_scale(self, S, P, movable=None, anchor=None, within=None, fallback=True):
        """Per-row scales (K,) for a transfer: only the points near a fold give way.

        A row with scale ``w`` gets the target ``A + w (P - A)``, ``A`` the ``anchor``
        (K, 2) (None: ``S``, i.e. the row's displacement shrinks). ``movable`` (K,) bool
        marks the rows that may give way (None: all): makeup keeps the template's eyes,
        brows and lips registered while a jaw point a turned face cannot reach is let go
        part of the way. ``within`` (M, 2): the polygon whose hull the transfer is seen in
        (None: the targets' hull shrunk by ``FACE_SHRINK``). After ``LOCAL_STEPS`` local
        rounds (``fallback``) the movable rows' scales, then all, shrink together (secant
        steps, as :meth:`scale`, at most 8 each) until the field passes; with an anchor of
        ``S`` it passes by then on the clips tried (scales 0 are no warp). Returns (scales,
        minimum determinant).
        """
        A = S if anchor is None else anchor
        w = np.ones(len(P))
        free = np.ones(len(P), bool) if movable is None else np.asarray(movable, bool)
        # Rows not marked movable still give way, but slowly: only where the movable ones
        # near a fold cannot undo it (a torn eye is worse than a slightly shifted one).
        give = np.where(free, 0.5, 0.7)
        if within is None:
            c = P.mean(axis=0)
            within = c + FACE_SHRINK * (P - c)

        def check(w):
            return field_min_det(S, A + w[:, None] * (P - A), self.size, within=within,
                                 where=True)  # fmt: skip

        det, at = check(w)
        for _ in range(LOCAL_STEPS):
            if det >= self.dense_min or at is None:
                return w, det
            d = np.linalg.norm(P - np.asarray(at), axis=1)
            near = np.argsort(d)[:4]
            w[near] *= give[near]
            det, at = check(w)
        if not fallback:
            return w, det
        # Still folding: the points near it are not the whole cause (a turned face's
        # outline pulls on the whole side). The movable rows give way together first, by
        # one factor, then (if they alone cannot undo it) every row.
        aim = self.dense_min + 0.03
        for rows in (free, np.ones(len(P), bool)):
            for _ in range(8):
                if det >= self.dense_min or at is None:
                    return w, det
                k = min(max((1.0 - aim) / max(1.0 - det, 1e-6), 0.1), 0.9)
                w = np.where(rows, w * k, w)
                det, at = check(w)
                if rows.all() or w[rows].max() > 0.02:
                    continue
                break
        return w, det

    def _transfer_raw(self, u: int, points):
        """Frame ``u``'s own per-row scales (len(P),) and determinant (cached), searched
        from 1 with the fallback; None without a face (``points(u)`` None)."""
        if u not in self.raw:
            from tssw.modes.base import warp_rows

            got = points(u)
            self.raw[u] = None
            if got is not None:
                S, P, within = got
                rows = warp_rows(len(P))
                ok = np.isfinite(S[rows]).all(1) & np.isfinite(P[rows]).all(1)
                if ok.sum() >= 3:
                    free = ~np.isin(rows, FIXED_ROWS)
                    w, det = self.local_scale(S[rows][ok], P[rows][ok], free[ok], within=within)
                    full = np.ones(len(P))
                    full[rows[ok]] = w
                    self.raw[u] = (full, det)
        return self.raw[u]

    def transfer(self, t: int, points, n_frames: int, fps: float) -> np.ndarray:
        """Limited targets (all rows) of frame ``t`` of a transfer anchored on its source
        points (makeup), temporally coherent and the same in whatever order frames come.

        ``points(u) -> (S, P, within)`` gives frame ``u``'s source points, targets (68 + F,
        2) and composited outline (:func:`transfer_region`), or None without a face. Every
        frame's own scales (:meth:`local_scale`, cached) are eroded over ``+-r`` frames and
        the erosions averaged over ``+-r`` (``r`` = :data:`COHERENT_S` seconds), per row, as
        the geometric modes' scale: at most the frame's own scale in every row, and smooth.
        Frame ``t`` applies that when its field passes, else the minimum with its own
        scales, else its own. On the shared clip the per-frame search alone let the
        template's jaw points jump by up to 0.76 of their way between frames (added flicker
        0.099); the coherent scales move at most 0.05 a frame (flicker 0.053). A frame
        asked for cold costs the search on ``4 r + 1`` frames (158 ms at 720p, 25 fps), the
        next one a single search.
        """
        got = points(t)
        if got is None:
            raise ValueError(f"frame {t} has no face to limit")
        S, P, within = (np.asarray(got[0], np.float64), np.asarray(got[1], np.float64), got[2])
        if t not in self.scales:
            own = self._transfer_raw(t, points)
            if own is None:
                return P
            from tssw.modes.base import warp_rows

            r = max(1, int(round(COHERENT_S * float(fps))))

            def rows_scales(u):
                x = self._transfer_raw(u, points)
                return x[0] if x is not None and len(x[0]) == len(P) else None

            # per row: at most the frame's own scales in every row, and smooth
            mean = erode_then_mean(t, r, n_frames, rows_scales)
            rows = warp_rows(len(P))
            ok = np.isfinite(S[rows]).all(1) & np.isfinite(P[rows]).all(1)
            w, det = own
            for cand in (mean, np.minimum(mean, own[0])):
                target = (S + cand[:, None] * (P - S))[rows][ok]
                d = field_min_det(S[rows][ok], target, self.size, within=within)
                if d >= self.dense_min:
                    w, det = cand, d
                    break
            self._weights[t] = w
            self.scales[t] = (float(w[rows][ok].min()), det)
        w = self._weights[t][:, None]
        return np.where(np.isfinite(S), S + w * (P - S), P)

    def limit(self, t: int, S: np.ndarray, P: np.ndarray, anchor=None, movable=None,
              within=None):  # fmt: skip
        """Limited targets (all rows) of frame ``t``.

        Geometric modes: ``S + s (P - S)`` with the frame's guard scale ``s``. Transfer
        modes (``face_only``): per-row ``A + w (P - A)`` (:meth:`local_scale`; ``anchor`` A
        defaults to ``S``, ``movable`` (len(P),) bool to all rows but ``FIXED_ROWS``,
        ``within`` the polygon the transfer is seen in, e.g. :func:`transfer_region`).
        With the default anchor (scales 0: no warp at all) the search ends with every row
        giving way; with another anchor (replacement: the frame's own points, where scales
        0 register the whole inner face onto the frame's and fold more, not less) only the
        local rounds run. A transfer anchored on its source points is better served by
        :meth:`transfer` (coherent over time).
        """
        from tssw.modes.base import warp_rows

        P = np.asarray(P, dtype=np.float64)
        S = np.asarray(S, dtype=np.float64)
        if self.size is None:
            raise RuntimeError("FoldGuard.reset(clip) was not called")
        rows = warp_rows(len(P))
        ok = np.isfinite(S[rows]).all(1) & np.isfinite(P[rows]).all(1)
        if ok.sum() < 3:
            return P
        if self.face_only:
            A = S if anchor is None else np.asarray(anchor, dtype=np.float64)
            if t not in self.scales:
                free = ~np.isin(rows, FIXED_ROWS) if movable is None else np.asarray(movable)[rows]
                w, det = self.local_scale(S[rows][ok], P[rows][ok], free[ok], A[rows][ok],
                                          within=within, fallback=anchor is None)  # fmt: skip
                full = np.ones(len(P))
                full[rows[ok]] = w
                self._weights[t] = full
                self.scales[t] = (float(w.min()), det)
            w = self._weights[t][:, None]
            return np.where(np.isfinite(A), A + w * (P - A), P)
        if t not in self.raw:
            self.raw[t] = self._scale_rows(S[rows], P[rows], ok)
        if t not in self.scales:
            self.scales[t] = (self.coherent(t), self.raw[t][1]) if self.clip else self.raw[t]
        s = self.scales[t][0]
        if s >= 1.0:
            return P
        return np.where(np.isfinite(S), S + s * (P - S), P)

    def _raw(self, u: int) -> float:
        """Frame ``u``'s own limit (cached), from the clip's points and the mode's edit."""
        if u not in self.raw:
            from tssw.modes.base import warp_rows

            S = self.clip.control_points(u)
            P = np.asarray(self.edit(u, S), dtype=np.float64)
            rows = warp_rows(len(P))
            ok = np.isfinite(S[rows]).all(1) & np.isfinite(P[rows]).all(1)
            done = ok.sum() >= 3
            self.raw[u] = self._scale_rows(S[rows], P[rows], ok) if done else (1.0, 1.0)
        return self.raw[u][0]

    def coherent(self, t: int) -> float:
        """Frame ``t``'s applied scale: the mean over ``+-r`` of the erosion over ``+-r``.

        Every frame ``u`` of the mean has ``t`` inside its erosion window, so the result is
        at most ``t``'s own limit (monotone in ``s``: the triangle bound is the first root
        and the field's determinant moves towards 1 as ``s`` shrinks). Frames without a face
        take no part.
        """
        if not self._has[t]:
            return self.raw[t][0]
        mean = erode_then_mean(t, self.radius, len(self._has),
                               lambda u: self._raw(u) if self._has[u] else None)  # fmt: skip
        return min(float(mean), self.raw[t][0])

    def report(self) -> dict:
        """What the guard did over the frames seen so far (JSON-friendly)."""
        if not self.scales:
            return {"guard_frames": 0, "guard_limited": 0, "guard_note": "no frame edited"}
        s = np.array([v[0] for v in self.scales.values()])
        det = np.array([v[1] for v in self.scales.values()])
        limited = int((s < 1.0).sum())
        note = (
            "no frame needed limiting"
            if limited == 0
            else f"{limited} of {len(s)} frames limited to keep the warp from folding "
            f"({'points near a fold moved' if self.face_only else 'edit scaled'} to "
            f"{s.min():.0%} at least, {np.median(s[s < 1]):.0%} median)"
        )
        return {
            "guard_frames": len(s),
            "guard_limited": limited,
            "guard_min_scale": float(s.min()),
            "guard_min_det_estimate": float(det.min()),
            "guard_note": note,
        }
