"""Face replacement (paper Sec. 5.3): a source clip's face into the target clip.

1. Both clips' landmarks; the source is retimed to the target's expressions by DTW
   (:mod:`retiming`), or shifted by a user offset.
2. The retimed source frame's points are projected onto the target frame by the affine fit of
   their stable points (smoothed over the clip so the face does not jitter); the source
   frame is moved by that affine and TSSW warps it so its jaw and forehead land on the
   target's outline (the inner face keeps the source's own shape: that is the identity).
3. Composite: the seam runs inside the target's face boundary (the outline shrunk by
   ``inset`` x face width); the source's lightness is matched to the target's by a
   per-frame gain in CIELAB L, smoothed over time (an exponential moving average), so the
   face does not pulse; then Poisson blending.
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


@dataclass(frozen=True)
class ReplacementParams:
    """Parameters of the replacement mode.

    source : the clip whose face is pasted.
    offset : None to retime by DTW, else target frame t shows source frame t + offset.
    inset : seam inside the face outline, as a fraction of the face width, in [0, 0.3].
    gain_smoothing : EMA weight of the newest frame's luminance gain, in (0, 1].
    """

    source: str | Path
    offset: int | None = None
    inset: float = 0.06
    gain_smoothing: float = 0.1

    def __post_init__(self):
        if not Path(self.source).is_file():
            raise FileNotFoundError(f"source clip not found: {self.source}")
        check_range("inset", self.inset, 0.0, 0.3)
        check_range("gain_smoothing", self.gain_smoothing, 0.0, 1.0, lo_open=True)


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
        self._gain = None
        self.guard = guard.FoldGuard(face_only=True)

    def attach_landmarks(self, path, seq) -> None:
        """Receive the source clip's landmark sequence (the pipeline tracks and caches it)."""
        self.source_seq = seq

    def prepare(self, clip: Clip) -> None:
        if self.source_seq is None:
            raise ValueError("the source clip's landmarks were not attached")
        self.clip = clip
        self._gain = None
        self.guard.reset(clip)
        src = self.source_seq.points
        self.map = retime(src, clip.points, self.params.offset)
        ok = clip.has_face() & np.isfinite(src[self.map]).all(axis=(1, 2))
        self.ok = ok
        mats = np.tile(np.eye(2, 3), (clip.n_frames, 1, 1))
        for t in np.flatnonzero(ok):
            S = src[self.map[t]]
            mats[t] = pose.fit_affine(S[pose.STABLE68], clip.points[t][pose.STABLE68])
        self.align = smooth_transforms(mats, ok)
        fh = self.source_seq.forehead
        self.source_forehead = fh if clip.forehead is not None and np.isfinite(fh).any() else None

    def _source_points(self, t: int) -> np.ndarray:
        s = self.map[t]
        S = self.source_seq.points[s]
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
            P = self.guard.limit(t, S, P)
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
        if not self.ok[t]:
            return frame, self.clip.control_points(t)
        H, W = frame.shape[:2]
        src = self._source_frame(int(self.map[t]))
        aligned = cv2.warpAffine(
            src, self.align[t], (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        return aligned, self._warp_source_points(t)

    def composite(self, t, frame, warped, Q, P) -> np.ndarray:
        if not self.ok[t]:
            return frame
        Q68 = np.asarray(Q[:68], dtype=np.float64)
        forehead = Q[68:75] if len(Q) >= 75 else None
        mask = blending.face_mask(frame.shape[:2], Q68, forehead, shrink=self.params.inset)
        inside = mask > 0
        if not inside.any():
            return frame
        box = blending.box_of(mask, pad=4)
        x0, y0, x1, y1 = box
        crop = (slice(y0, y1), slice(x0, x1))
        lab_t = blending.to_lab(frame[crop])
        lab_s = blending.to_lab(warped[crop])
        m = inside[crop]
        raw = float(lab_t[..., 0][m].mean() / max(lab_s[..., 0][m].mean(), 1e-3))
        k = self.params.gain_smoothing
        self._gain = raw if self._gain is None else (1 - k) * self._gain + k * raw
        lab_s[..., 0] = np.clip(lab_s[..., 0] * self._gain, 0, 100)
        src = warped.copy()
        src[crop] = blending.from_lab(lab_s)
        return blending.poisson_blend(src, frame, mask, work_size=200)

    def report(self) -> dict:
        """What the fold guard did (:mod:`tssw.modes.guard`)."""
        return self.guard.report()

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()
        if self._reader is not None:
            self._reader.close()
        self._reader = self._frames = None
