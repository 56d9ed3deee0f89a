"""Face replacement (paper Sec. 5.3): a source clip's face into the target clip.

1. Both clips' landmarks; the source is retimed to the target's expressions by DTW
   (:mod:`retiming`), or shifted by a user offset.
2. The retimed source frame's points are projected onto the target frame by the affine fit of
   their stable points (smoothed over the clip so the face does not jitter); the source
   frame is moved by that affine and TSSW warps it so its jaw and forehead land on the
   target's outline (the inner face keeps the source's own shape: that is the identity).
3. Composite: the seam runs inside the target's face boundary (the outline shrunk by
   ``inset`` x face width, and off the hairline: the forehead points are lowered by
   ``hairline`` of their height above the brows, so no hair of either face is cut); the
   source's colour statistics (mean and spread of CIELAB L, a, b inside the mask) are
   matched to the target's every frame, the statistics smoothed over time (an
   exponential moving average, ``tone_smoothing``) so the tone does not flicker; then
   Poisson blending with a feathered edge (``feather`` x face width).

The source frame is resampled once (bicubic): the image the warper moves is not the
aligned source but its *coordinates* (an (H, W, 2) float32 image holding, at every target
pixel near the face, the source-frame position the alignment takes it from). The warper's
bicubic remap reproduces those linear coordinates (to OpenCV's 1/32 px map precision), so
``composite`` receives ``A^-1(p + f(p))`` for every pixel and samples the source frame
there in one ``cv2.remap``: no second interpolation softens the face.
``report()`` gives the retiming (mean source-minus-target offset and its range).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tssw.landmarks.similarity import smooth_transforms
from tssw.modes import blending, guard, pose
from tssw.modes.base import Clip, check_range
from tssw.modes.retiming import retime

_INNER = np.arange(17, 68)  # brows, nose, eyes, mouth: taken from the source
#: Degrees of yaw beyond which a source turned the other way than the target is mirrored.
MIRROR_YAW = 8.0


@dataclass(frozen=True)
class ReplacementParams:
    """Parameters of the replacement mode.

    source : the clip whose face is pasted.
    offset : None to retime by DTW, else target frame t shows source frame t + offset.
    inset : seam inside the face outline, as a fraction of the face width, in [0, 0.3].
    hairline : share of the forehead's height (brows to forehead points) the seam stays
        below the hairline, in [0, 1].
    feather : width of the seam's soft edge, as a fraction of the face width, in [0, 0.2].
    tone_smoothing : EMA weight of the newest frame's colour statistics, in (0, 1].
    """

    source: str | Path
    offset: int | None = None
    inset: float = 0.05
    hairline: float = 0.5
    feather: float = 0.04
    tone_smoothing: float = 0.1

    def __post_init__(self):
        if not Path(self.source).is_file():
            raise FileNotFoundError(f"source clip not found: {self.source}")
        check_range("inset", self.inset, 0.0, 0.3)
        check_range("hairline", self.hairline, 0.0, 1.0)
        check_range("feather", self.feather, 0.0, 0.2)
        check_range("tone_smoothing", self.tone_smoothing, 0.0, 1.0, lo_open=True)


class ReplacementMode:
    """Paste the (retimed) source face into every target frame."""

    name = "replacement"

    def __init__(self, params: ReplacementParams):
        self.params = params
        self.source_paths = (str(params.source),)
        self.source_seq = None
        self._reader = None
        self._frames = None
        self._current = (-1, None)
        self._stats = None
        self.guard = guard.FoldGuard(face_only=True)

    def attach_landmarks(self, path, seq) -> None:
        """Receive the source clip's landmark sequence (the pipeline tracks and caches it)."""
        self.source_seq = seq

    def prepare(self, clip: Clip) -> None:
        if self.source_seq is None:
            raise ValueError("the source clip's landmarks were not attached")
        self.clip = clip
        self._stats = None
        self._last_t = None
        self.guard.reset(clip)
        src = self.source_seq.points
        self.mirrored = self._turned_the_other_way(src, clip, self.source_seq.video)
        if self.mirrored:
            from tssw.landmarks.layout import mirror68

            src = mirror68(src, self.source_seq.video.width)
        self.source_points = src
        self.map = retime(src, clip.points, self.params.offset)
        ok = clip.has_face() & np.isfinite(src[self.map]).all(axis=(1, 2))
        self.ok = ok
        mats = np.tile(np.eye(2, 3), (clip.n_frames, 1, 1))
        for t in np.flatnonzero(ok):
            S = src[self.map[t]]
            mats[t] = pose.fit_affine(S[pose.STABLE68], clip.points[t][pose.STABLE68])
        self.align = smooth_transforms(mats, ok)
        fh = self.source_seq.forehead
        if self.mirrored and fh is not None:
            fh = fh[:, ::-1].copy()
            fh[..., 0] = (self.source_seq.video.width - 1) - fh[..., 0]
        self.source_forehead = fh if clip.forehead is not None and np.isfinite(fh).any() else None

    @staticmethod
    def _turned_the_other_way(src: np.ndarray, clip: Clip, video) -> bool:
        """True when the two faces are turned to opposite sides (median yaw beyond
        ``MIRROR_YAW`` each): then the source is mirrored, or the target's near cheek
        would have to come from the source's hidden one."""
        from tssw.modes.template import head_pose

        def median_yaw(points, size):
            ok = np.flatnonzero(np.isfinite(points).all(axis=(1, 2)))
            if len(ok) == 0:
                return 0.0
            pick = ok[np.linspace(0, len(ok) - 1, min(len(ok), 15)).astype(int)]
            return float(np.median([head_pose(points[i], size)[0] for i in pick]))

        ys = median_yaw(src, (video.height, video.width))
        yt = median_yaw(clip.points, clip.size)
        return ys * yt < 0 and min(abs(ys), abs(yt)) > MIRROR_YAW

    def _source_points(self, t: int) -> np.ndarray:
        s = self.map[t]
        S = self.source_points[s]
        if self.source_forehead is not None:
            S = np.vstack([S, self.source_forehead[s]])
        return pose.apply(self.align[t], S)

    def _warp_source_points(self, t: int) -> np.ndarray:
        """The warped image's points, rows like the target's (the frame's forehead rows
        stand in when the source has none)."""
        S = self._source_points(t)
        Q = self.clip.control_points(t)
        if len(S) < len(Q):
            S = np.vstack([S, Q[len(S) :]])
        return S

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        P = np.array(Q, dtype=np.float64)
        if self.ok[t]:
            S = self._warp_source_points(t)
            P[_INNER] = S[_INNER]
            # A source face that cannot reach the target's outline without folding takes
            # on part of the target's own inner shape there (not a torn face).
            movable = np.zeros(len(P), bool)
            movable[_INNER] = True
            P = self.guard.limit(t, S, P, anchor=Q, movable=movable)
        return P

    def _source_frame(self, i: int) -> np.ndarray:
        from tssw.video import open_video

        if self._reader is None:
            self._reader = open_video(str(self.params.source))
        index, frame = self._current
        if i == index:
            return frame
        if self._frames is None or i < index:
            self._frames = self._reader.frames(i)
        # Frames come in order; skip ahead to i (the retiming map never goes backwards).
        item = next(self._frames)
        while item[0] < i:
            item = next(self._frames)
        self._current = item
        return item[1]

    def source_image(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 2) float32 source-frame coordinates (x, y) of the target's pixels near
        the face (zero elsewhere, which the warp never shows), and their points."""
        if not self.ok[t]:
            return frame, self.clip.control_points(t)
        H, W = frame.shape[:2]
        S = self._warp_source_points(t)
        Q = self.clip.control_points(t)
        pts = np.vstack([S, Q])
        pts = pts[np.isfinite(pts).all(axis=1)]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.3 * (hi - lo).max()  # the warper's ring sits 0.2 face sizes out
        x0, y0 = np.maximum(np.floor(lo - pad), 0).astype(int)
        x1, y1 = np.minimum(np.ceil(hi + pad), (W, H)).astype(int)
        coords = np.zeros((H, W, 2), np.float32)
        if x1 > x0 and y1 > y0:
            inv = pose.invert(self.align[t])
            if self.mirrored:  # the alignment is of the flipped source: x -> w - 1 - x
                inv = np.array([[-1.0, 0.0, self.source_seq.video.width - 1.0],
                                [0.0, 1.0, 0.0]]) @ np.vstack([inv, [0.0, 0.0, 1.0]])  # fmt: skip
            xs = np.arange(x0, x1, dtype=np.float64)
            ys = np.arange(y0, y1, dtype=np.float64)
            box = coords[y0:y1, x0:x1]
            box[..., 0] = inv[0, 0] * xs[None, :] + inv[0, 1] * ys[:, None] + inv[0, 2]
            box[..., 1] = inv[1, 0] * xs[None, :] + inv[1, 1] * ys[:, None] + inv[1, 2]
        return coords, S

    def resample(self, t: int, coords: np.ndarray) -> np.ndarray:
        """The source frame of target frame ``t`` sampled (bicubic, once) at the (h, w, 2)
        source coordinates ``coords`` (a crop of the warped :meth:`source_image`)."""
        src = self._source_frame(int(self.map[t]))
        xy = np.ascontiguousarray(coords, dtype=np.float32)
        return cv2.remap(src, xy[..., 0], xy[..., 1], cv2.INTER_CUBIC,
                         borderMode=cv2.BORDER_REPLICATE)  # fmt: skip

    def seam_mask(self, shape_hw, Q: np.ndarray) -> np.ndarray:
        """uint8 (H, W) mask of the pasted face: the outline shrunk by ``inset``, the
        forehead points lowered off the hairline by ``hairline``."""
        Q68 = np.asarray(Q[:68], dtype=np.float64)
        forehead = None
        if len(Q) >= 75 and np.isfinite(Q[68:75]).all():
            brow = Q68[pose.BROWS].mean(axis=0)
            forehead = Q[68:75] + self.params.hairline * (brow - Q[68:75])
        return blending.face_mask(shape_hw, Q68, forehead, shrink=self.params.inset)

    def composite(self, t, frame, warped, Q, P) -> np.ndarray:
        if not self.ok[t]:
            return frame
        Q68 = np.asarray(Q[:68], dtype=np.float64)
        mask = self.seam_mask(frame.shape[:2], Q)
        box = blending.box_of(mask, pad=4)
        if box is None:
            return frame
        x0, y0, x1, y1 = box
        crop = (slice(y0, y1), slice(x0, x1))
        lab_t = blending.to_lab(frame[crop])
        lab_s = blending.to_lab(self.resample(t, warped[crop]))
        m = mask[crop]
        # Colour statistics (mean, spread of L, a, b) of both faces inside the seam.
        mt, st = cv2.meanStdDev(lab_t, mask=m)
        ms, ss = cv2.meanStdDev(lab_s, mask=m)
        now = np.stack([mt.ravel(), st.ravel() + 1e-3, ms.ravel(), ss.ravel() + 1e-3])
        k = self.params.tone_smoothing
        fresh = self._stats is None or self._last_t is None or abs(t - self._last_t) > 1
        self._stats = now if fresh else (1 - k) * self._stats + k * now
        self._last_t = t
        mu_t, sd_t, mu_s, sd_s = self._stats
        # Spread ratios bounded: a matched tone, not a different contrast.
        gain = np.clip(sd_t / sd_s, 0.7, 1.4)
        lab_s = (lab_s - mu_s) * gain + mu_t
        lab_s[..., 0] = np.clip(lab_s[..., 0], 0, 100)
        src = blending.from_lab(lab_s.astype(np.float32))
        width = np.ptp(Q68[pose.JAW, 0])
        edge = max(self.params.feather * width, 1.5)
        # Blended on the face's box only (the mask lies inside it): no full-frame copies.
        out = frame.copy()
        out[crop] = blending.poisson_blend(src, frame[crop], mask[crop], work_size=96,
                                           feather_px=edge)  # fmt: skip
        return out

    def retiming(self) -> dict:
        """How the source was retimed: source-minus-target frame offsets over face frames."""
        idx = np.flatnonzero(self.ok)
        if len(idx) == 0:
            return {"retime_mean_offset": None, "retime_note": "no frame had both faces"}
        off = self.map[idx] - idx
        how = "DTW" if self.params.offset is None else "fixed offset"
        mirror = "; the source is mirrored (its face is turned the other way)"
        return {
            "source_mirrored": bool(self.mirrored),
            "retime_mean_offset": float(off.mean()),
            "retime_min_offset": int(off.min()),
            "retime_max_offset": int(off.max()),
            "retime_note": f"source retimed by {how}: mean offset {off.mean():+.1f} frames "
            f"(range {int(off.min()):+d} .. {int(off.max()):+d})"
            + (mirror if self.mirrored else ""),
        }

    def report(self) -> dict:
        """The retiming and what the fold guard did (:mod:`tssw.modes.guard`)."""
        return {**self.guard.report(), **self.retiming()}

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()
        if self._reader is not None:
            self._reader.close()
        self._reader = self._frames = None
