"""``Warper``: the per-shot warping object every mode, benchmark and the editor go through.

Backward mapping (method.md): with ``Q`` the landmarks found in a frame and ``P`` where they
should end up, the two surfaces hold ``z = Q - P`` at ``P`` and the output is
``out(p) = in(p + f(p))``, sampled bicubically. Pixels outside the face's ROI are copied.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from tssw.baselines.mls import mls_field
from tssw.baselines.tps import tps_field
from tssw.landmarks.similarity import fit_similarity
from tssw.lattice import LatticeGrid
from tssw.mba import mba
from tssw.motion import estimate_face_motion, transport_lattice
from tssw.region import face_region, roi_node_mask
from tssw.solver_box import fft_friendly_box, tssw_step_box

METHODS = ("tssw", "mba", "mls-rigid", "mls-similarity", "tps")
SUBPIXEL_EPS = 1.0 / 64
# The paper's alpha; beta raised from its 1.0. `tssw bench coherence` (sigma = 1 px, static
# and moving head) gave beta = 1: 2.15x less jitter than per-frame MBA with 65% of the edit
# undone; beta = 5: 2.45x with 30% undone (better on both counts); beta = 20: 2.1x, 11%.
DEFAULT_ALPHA = 0.8
DEFAULT_BETA = 5.0
# Upper bounds: far past any setting that renders sense (the studies above span beta 1-20);
# 1e9 used to be accepted and rendered nonsense silently.
MAX_ALPHA = 100.0
MAX_BETA = 1000.0


class Warper:
    """Warp a shot's frames so their landmarks ``Q_t`` move to the targets ``P_t``.

    Parameters
    ----------
    height, width : int
        Output frame size.
    level : int, default 6
        Finest lattice level (spacing ``min(H, W) / 2**level``).
    alpha, beta : float
        TSSW smoothness and feature-point weights (> 0). The default beta is 5, not the
        paper's 1: see ``DEFAULT_BETA`` and the README's coherence table.
    method : {"tssw", "mba", "mls-rigid", "mls-similarity", "tps"}
        ``tssw`` starts each shot with MBA and then steps with the temporal energy; the
        others solve every frame alone (the baselines).
    motion_compensation : bool or {"image", "landmarks"}
        Move the previous lattice with the face's motion between the two frames before the
        TSSW step: ``True``/``"image"`` measures it by sparse optical flow on the face
        (``tssw.motion``), ``"landmarks"`` takes the least-squares similarity between the two
        frames' points (it sees motion on a flat or dark face too), so the temporal term
        follows the face instead of penalising its motion like noise.
    rtol, maxiter : float, int
        CG tolerance and iteration cap of the TSSW step.

    Attributes
    ----------
    stats : dict
        After each call: ``method``, ``points_used`` (feature points that entered the fit),
        ``cg_iterations``, ``residual_rms`` (px, ``f(P) - z`` over the feature points),
        ``roi`` (x0, y0, x1, y1) where pixels changed (None when none did), ``start_level``, ``motion`` (2x3 or None) and per-stage
        times in ms (``t_solve``, ``t_surface``, ``t_remap``).
    psi : ndarray or None
        The current ``(2, m, n)`` lattices (lattice methods only).
    """

    def __init__(
        self,
        height: int,
        width: int,
        level: int = 6,
        alpha: float = DEFAULT_ALPHA,
        beta: float = DEFAULT_BETA,
        method: str = "tssw",
        motion_compensation: bool = False,
        rtol: float = 1e-6,
        maxiter: int = 100,
    ):
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
        if not (np.isfinite(alpha) and 0 < alpha <= MAX_ALPHA):
            raise ValueError(f"alpha must be in (0, {MAX_ALPHA:g}], got {alpha:g}")
        if not (np.isfinite(beta) and 0 < beta <= MAX_BETA):
            raise ValueError(f"beta must be in (0, {MAX_BETA:g}], got {beta:g}")
        self.grid = LatticeGrid(height, width, level)
        self.height, self.width = self.grid.height, self.grid.width
        self.alpha, self.beta = float(alpha), float(beta)
        self.method = method
        if motion_compensation not in (False, True, "image", "landmarks"):
            raise ValueError(
                f"motion_compensation must be False, 'image' or 'landmarks'; got {motion_compensation!r}"
            )
        self.motion_source = (
            None if not motion_compensation else "landmarks" if motion_compensation == "landmarks"
            else "image"
        )  # fmt: skip
        self.motion_compensation = self.motion_source == "image"
        self.rtol, self.maxiter = rtol, maxiter
        self.stats: dict = {}
        xs = np.arange(self.width, dtype=np.float32)
        ys = np.arange(self.height, dtype=np.float32)
        self._xs, self._ys = xs, ys
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame: the next call starts from MBA (a cut, a lost face)."""
        self.psi = None
        self._prev_gray = None
        self._prev_box = None
        self._prev_q = None
        self._cur_q = None

    # -- public ---------------------------------------------------------------------------
    def warp(self, frame: np.ndarray, Q: np.ndarray, P: np.ndarray):
        """Warp one frame.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3) or (H, W), uint8 or float
            The frame, of the warper's size.
        Q, P : ndarray, shape (K, 2)
            Detected landmarks and edited targets, ``(x, y)`` pixels; NaN rows are skipped.

        Returns
        -------
        warped : ndarray, like ``frame``
        field : ndarray, float32, shape (2, H, W)
            Backward displacement ``(dx, dy)``: ``warped[p] = frame[p + field[:, p]]``.
        """
        frame = np.asarray(frame)
        if frame.shape[:2] != (self.height, self.width):
            raise ValueError(
                f"frame is {frame.shape[1]}x{frame.shape[0]}, the warper is "
                f"{self.width}x{self.height}"
            )
        gray = None
        if self.motion_compensation:
            gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        field_roi, roi = self._solve(Q, P, gray=gray)
        t0 = time.perf_counter()
        out = frame.copy()
        # A zero field (P == Q) returns the frame untouched, bit for bit.
        if field_roi is not None:
            _remap_active(frame, out, field_roi, roi, self._xs, self._ys)
        self.stats["t_remap"] = 1e3 * (time.perf_counter() - t0)
        return out, self._full_field(field_roi, roi)

    def warp_image(self, image: np.ndarray, Q: np.ndarray, P: np.ndarray):
        """Warp another image (e.g. a makeup template) onto this warper's frame.

        Parameters
        ----------
        image : ndarray, shape (h, w, 3) or (h, w)
            Any size; ``Q`` are its landmarks.
        Q : ndarray, shape (K, 2)
            Landmarks in ``image``.
        P : ndarray, shape (K, 2)
            Where they go in the output frame.

        Returns
        -------
        warped : ndarray, shape (H, W, ...) of the warper's size
            Black outside the ROI (the image has no meaning there).
        field : ndarray, float32, shape (2, H, W)
            Backward displacement into ``image``'s pixel coordinates (0 outside the ROI).

        Notes
        -----
        The similarity ``S`` that best maps ``P`` to ``Q`` carries the rigid part of the
        map analytically; the surfaces hold only the non-rigid rest ``Q - S(P)``, pinned to
        zero on the ring like a frame edit. The returned field includes both.
        """
        image = np.asarray(image)
        Q = np.asarray(Q, dtype=float)
        P = np.asarray(P, dtype=float)
        if Q.shape != P.shape or Q.ndim != 2 or Q.shape[1] != 2:
            raise ValueError(f"Q and P must both be (K, 2); got {Q.shape} and {P.shape}")
        ok = np.isfinite(Q).all(1) & np.isfinite(P).all(1)
        if ok.sum() < 3:
            raise ValueError("warp_image needs at least 3 finite point pairs")
        sim, _ = cv2.estimateAffinePartial2D(P[ok], Q[ok], method=cv2.LMEDS)
        if sim is None:
            raise ValueError("cannot fit a similarity between the image and frame points")
        rigid = P @ sim[:, :2].T + sim[:, 2]
        nonrigid, sub = self._solve(P + (Q - rigid), P, gray=None)
        t0 = time.perf_counter()
        roi = self._region.roi
        self.stats["roi"] = roi
        x0, y0, x1, y1 = roi
        gx = self._xs[None, x0:x1]
        gy = self._ys[y0:y1, None]
        sim32 = sim.astype(np.float32)
        field_roi = np.stack(
            [
                sim32[0, 0] * gx + sim32[0, 1] * gy + sim32[0, 2] - gx,
                sim32[1, 0] * gx + sim32[1, 1] * gy + sim32[1, 2] - gy,
            ]
        )
        if nonrigid is not None:
            field_roi[:, sub[1] - y0 : sub[3] - y0, sub[0] - x0 : sub[2] - x0] += nonrigid
        out = np.zeros((self.height, self.width) + image.shape[2:], image.dtype)
        out[y0:y1, x0:x1] = cv2.remap(
            image, field_roi[0] + gx, field_roi[1] + gy, cv2.INTER_CUBIC,
            borderMode=cv2.BORDER_REPLICATE,
        )  # fmt: skip
        self.stats["t_remap"] = 1e3 * (time.perf_counter() - t0)
        return out, self._full_field(field_roi, roi)

    def field(self, Q: np.ndarray, P: np.ndarray) -> np.ndarray:
        """Advance the state like :meth:`warp` and return only the (2, H, W) field."""
        field_roi, roi = self._solve(Q, P, gray=None)
        return self._full_field(field_roi, roi)

    def step(self, Q: np.ndarray, P: np.ndarray, frame: np.ndarray | None = None) -> None:
        """Advance the state by one frame without evaluating surfaces or warping.

        For warming up a preview from a window of frames before the one shown: the lattice
        after ``step`` calls equals the one :meth:`warp` would leave. ``frame`` is needed only
        with motion compensation (the motion is measured from the image).
        """
        gray = None
        if self.motion_compensation and frame is not None:
            frame = np.asarray(frame)
            gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        self._solve(Q, P, gray=gray, surfaces=False)

    # -- internals ------------------------------------------------------------------------
    def _full_field(self, field_roi, roi) -> np.ndarray:
        # np.zeros is calloc-backed: untouched pages cost nothing, so a full-frame field is
        # cheap even though only the ROI is written.
        field = np.zeros((2, self.height, self.width), np.float32)
        if field_roi is not None and roi is not None:
            x0, y0, x1, y1 = roi
            field[:, y0:y1, x0:x1] = field_roi
        return field

    def _solve(self, Q, P, gray, surfaces=True):
        """Fit this frame's displacement; return ``(field_roi (2, h, w), roi)``."""
        t0 = time.perf_counter()
        Q = np.asarray(Q, dtype=float)
        P = np.asarray(P, dtype=float)
        if Q.shape != P.shape or Q.ndim != 2 or Q.shape[1] != 2:
            raise ValueError(f"Q and P must both be (K, 2); got {Q.shape} and {P.shape}")
        ok = np.isfinite(Q).all(1) & np.isfinite(P).all(1)
        if not ok.any():
            raise ValueError("no usable point: every landmark pair has a NaN")
        self._cur_q = np.where(ok[:, None], Q, np.nan)
        Q, P = Q[ok], P[ok]
        region = face_region(np.vstack([Q, P]), self.height, self.width, self.grid.level)
        self._region = region
        z = Q - P
        ring = region.ring
        pts = np.vstack([P, ring])
        vals = np.vstack([z, np.zeros_like(ring)])
        inside = _inside(P, self.height, self.width)
        self.stats = {
            "method": self.method,
            "points_used": int(inside.sum()),
            "roi": region.roi,
            "start_level": region.start_level,
            "cg_iterations": 0,
            "motion": None,
        }
        if not inside.any():
            raise ValueError("no usable point: every target point is outside the frame")

        if self.method in ("tssw", "mba"):
            field_roi, roi = self._solve_lattice(pts, vals, P, z, region, gray, surfaces)
        elif not surfaces:  # per-frame baselines keep no state
            field_roi, roi = None, None
        else:
            field_roi, roi = self._solve_baseline(pts, vals, P, z, region), region.roi
        self.stats["roi"] = roi
        self.stats["t_solve"] = 1e3 * (time.perf_counter() - t0) - self.stats.get("t_surface", 0.0)
        self._prev_box = region.face_box
        return field_roi, roi

    def _solve_lattice(self, pts, vals, P, z, region, gray, surfaces=True):
        g = self.grid
        if self.method == "mba":
            psi = mba(g, pts, vals, start_level=region.start_level)
        elif self.psi is None:
            # A shot starts from MBA, kept to the same node box the TSSW steps use so the
            # second frame does not drop what MBA's coarse levels spilled beyond the ring.
            psi = mba(g, pts, vals, start_level=region.start_level)
            r0, r1, c0, c1 = fft_friendly_box(roi_node_mask(g, region.ring_roi))
            kept = np.zeros_like(psi)
            kept[:, r0:r1, c0:c1] = psi[:, r0:r1, c0:c1]
            psi = kept
        else:
            prev = self.psi
            if self.motion_compensation and gray is not None and self._prev_gray is not None:
                motion = estimate_face_motion(self._prev_gray, gray, self._prev_box)
                self.stats["motion"] = motion
                if motion is not None:
                    prev = transport_lattice(g, prev, motion)
            elif self.motion_source == "landmarks" and self._prev_q is not None:
                both = np.isfinite(self._prev_q).all(1) & np.isfinite(self._cur_q).all(1)
                if both.sum() >= 3:
                    motion = fit_similarity(self._prev_q[both], self._cur_q[both])
                    self.stats["motion"] = motion
                    prev = transport_lattice(g, prev, motion)
            # Only nodes whose support meets the ROI are solved for; the rest are held at
            # zero, so the state matches the picture and the smoothness term cannot creep
            # across the frame over a long shot (tssw.solver_box).
            box = fft_friendly_box(roi_node_mask(g, region.ring_roi))
            psi, info = tssw_step_box(
                g, prev, pts, vals, box, self.alpha, self.beta,
                rtol=self.rtol, maxiter=self.maxiter,
            )  # fmt: skip
            self.stats["cg_iterations"] = info.iterations
            self.stats["node_box"] = box
        self.psi = psi
        self._prev_gray = gray
        self._prev_q = self._cur_q
        fit = g.evaluate(psi, P[_inside(P, g.height, g.width)])
        zin = z[_inside(P, g.height, g.width)]
        self.stats["residual_rms"] = float(np.sqrt(np.mean(np.sum((fit - zin) ** 2, axis=1))))
        if not surfaces:
            return None, None
        t1 = time.perf_counter()
        # Only where the field reaches 1/64 px: OpenCV's remap quantizes coordinates to
        # 1/32 px, so smaller displacements give the input pixel anyway.
        active = g.active_roi(psi, SUBPIXEL_EPS)
        roi = _intersect(region.roi, active)
        field_roi = None if roi is None else g.surface(psi, roi)
        self.stats["t_surface"] = 1e3 * (time.perf_counter() - t1)
        return field_roi, roi

    def _solve_baseline(self, pts, vals, P, z, region):
        if self.method == "tps":
            field_roi = tps_field(pts, vals, region.roi)
        else:
            kind = self.method.split("-", 1)[1]
            # MLS maps target positions to source positions: controls P -> Q (ring fixed).
            field_roi = mls_field(pts, pts + vals, region.roi, kind=kind)
        # Residual at the feature points, sampled from the dense field.
        x0, y0, x1, y1 = region.roi
        inside = _inside(P, self.height, self.width)
        px = np.clip(np.round(P[inside, 0]).astype(int) - x0, 0, x1 - x0 - 1)
        py = np.clip(np.round(P[inside, 1]).astype(int) - y0, 0, y1 - y0 - 1)
        fit = field_roi[:, py, px].T
        self.stats["residual_rms"] = float(np.sqrt(np.mean(np.sum((fit - z[inside]) ** 2, axis=1))))
        self.stats["t_surface"] = 0.0
        return field_roi


def _inside(P, height, width):
    return (P[:, 0] >= -1) & (P[:, 0] <= width) & (P[:, 1] >= -1) & (P[:, 1] <= height)


def _remap_active(frame, out, field_roi, roi, xs, ys, band=16):
    """Bicubic remap of the pixels of ``roi`` whose displacement reaches SUBPIXEL_EPS.

    The active part of a face edit is round while the ROI is a box, so each band of
    ``band`` rows is remapped only between its first and last active columns.
    """
    x0, y0, x1, y1 = roi
    active = np.maximum(np.abs(field_roi[0]), np.abs(field_roi[1])) >= SUBPIXEL_EPS
    h = y1 - y0
    for r in range(0, h, band):
        cols = np.flatnonzero(active[r : r + band].any(axis=0))
        if len(cols) == 0:
            continue
        c0, c1 = cols[0], cols[-1] + 1
        rows = slice(r, min(r + band, h))
        map_x = field_roi[0, rows, c0:c1] + xs[None, x0 + c0 : x0 + c1]
        map_y = field_roi[1, rows, c0:c1] + ys[y0 + rows.start : y0 + rows.stop, None]
        out[y0 + rows.start : y0 + rows.stop, x0 + c0 : x0 + c1] = cv2.remap(
            frame, map_x, map_y, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE
        )


def _intersect(a, b):
    """Intersection of two (x0, y0, x1, y1) boxes, or None if either is None or it's empty."""
    if a is None or b is None:
        return None
    box = (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
    return box if box[0] < box[2] and box[1] < box[3] else None
