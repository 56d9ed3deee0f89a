"""Per-point confidence from region appearance: low where a part of the face is covered.

dlib's predictor always returns a face shape: with a hand over the mouth it fits the lips
onto the fingers, and the frame's confidence (:mod:`tssw.landmarks.confidence`) stays high.
This module compares, frame by frame, the look of each part of the face with how the same
track looked in earlier confident frames.

Each frame, the face is warped into a canonical frame (64 px between the outer eye corners)
by the similarity that maps its ``ANCHOR`` points (eye corners, nose) onto the mean shape,
so a part is sampled where it should be even when its own points were fitted onto an
occluder. Ten parts (:data:`PARTS`: the two sides of the jaw and the chin, the brows, the
eyes, the nose, the mouth) each give a descriptor from a fixed canonical box: a 9-bin
gradient-orientation histogram over 4x4 cells (unit norm) and the box's mean Lab colour.
A part's distance is to the nearest of its descriptors kept from earlier frames (older than
``skip`` frames, so the previous frame does not vouch for the current one). The distance
is scored against the part's own typical distance and against the other parts' (see
:class:`RegionAppearance`), so what the track has already shown (a mouth that opens, eyes
that blink) and changes of the whole face (a nod, blur) stay confident, and something never
seen on one part (fingers, a cup, a microphone) does not. Frames scoring high add to the
part's memory.
"""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

from tssw.landmarks.layout import mean_shape68
from tssw.landmarks.similarity import fit_similarity

#: Face parts and their iBUG-68 points (the subject's right is the image's left).
PARTS = {
    "jaw_right": tuple(range(0, 6)),
    "chin": tuple(range(6, 11)),
    "jaw_left": tuple(range(11, 17)),
    "brow_right": tuple(range(17, 22)),
    "brow_left": tuple(range(22, 27)),
    "nose": tuple(range(27, 36)),
    "eye_right": tuple(range(36, 42)),
    "eye_left": tuple(range(42, 48)),
    "mouth": tuple(range(48, 68)),
}
#: Coarser regions (what a report or a caller names), as unions of parts.
REGIONS = {
    "jaw": PARTS["jaw_right"] + PARTS["chin"] + PARTS["jaw_left"],
    "brows": PARTS["brow_right"] + PARTS["brow_left"],
    "eyes": PARTS["eye_right"] + PARTS["eye_left"],
    "nose": PARTS["nose"],
    "mouth": PARTS["mouth"],
}

CANON = 160  # canonical image side, pixels
EYES_PX = 64.0  # outer-eye-corner distance in the canonical image
CELL = 4  # cells per side of a part's box
SIZE = 32  # a part's box is resampled to SIZE x SIZE
KEEP = 8  # a part's first descriptors, never forgotten

_MEAN = mean_shape68()
#: Points the canonical frame is tied to: eye corners and the nose bridge, away from the
#: mouth and jaw (the parts most often covered).
ANCHOR = (36, 39, 42, 45, 27, 28, 29, 30)


def _canonical_shape() -> np.ndarray:
    m = _MEAN - _MEAN[list(ANCHOR)].mean(axis=0)
    m = m * (EYES_PX / np.linalg.norm(m[45] - m[36]))
    return m + np.array([CANON / 2, CANON / 2 - 8])


_CANON_PTS = _canonical_shape()


def _part_boxes() -> dict[str, tuple[int, int, int, int]]:
    """Fixed canonical boxes ``(x0, y0, x1, y1)``: a part's points plus a margin; the jaw
    parts are moved inward (their points lie on the face's outline, next to background)."""
    boxes = {}
    centre = _CANON_PTS[30]
    for name, idx in PARTS.items():
        p = _CANON_PTS[list(idx)]
        if name.startswith("jaw") or name == "chin":
            p = np.vstack([p, p + 0.45 * (centre - p)])
        lo, hi = p.min(axis=0) - 6, p.max(axis=0) + 6
        lo, hi = np.clip(lo, 0, CANON - 1), np.clip(hi, 1, CANON)
        boxes[name] = tuple(int(round(v)) for v in (*lo, *hi))
    return boxes


BOXES = _part_boxes()


def _hog(gray: np.ndarray) -> np.ndarray:
    """(SIZE, SIZE) float gray -> (CELL * CELL * 9,) unit-norm orientation histogram."""
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.sqrt(gx * gx + gy * gy)
    ang = (np.arctan2(gy, gx) % np.pi) / np.pi * 9  # unsigned, 9 bins
    b = np.minimum(ang.astype(np.int64), 8)
    c = SIZE // CELL
    cell = (np.arange(SIZE) // c)[:, None] * CELL + (np.arange(SIZE) // c)[None, :]
    h = np.bincount((cell * 9 + b).ravel(), weights=mag.ravel(), minlength=CELL * CELL * 9)
    n = np.linalg.norm(h)
    h = np.minimum(h / n, 0.2) if n > 1e-6 else h
    n = np.linalg.norm(h)
    return h / n if n > 1e-6 else h


def part_descriptors(frame: np.ndarray, points: np.ndarray) -> dict[str, np.ndarray]:
    """Per part, the (CELL*CELL*9 + 3,) descriptor of the face in ``frame`` whose 68 points
    are ``points``: orientation histogram, then the mean L, a, b divided by 100."""
    src = np.asarray(points, dtype=np.float64)[list(ANCHOR)]
    m = fit_similarity(src, _CANON_PTS[list(ANCHOR)])
    frame = np.asarray(frame)
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    canon = cv2.warpAffine(
        np.ascontiguousarray(frame[..., :3]), m, (CANON, CANON), flags=cv2.INTER_LINEAR
    )
    lab = cv2.cvtColor(canon, cv2.COLOR_BGR2LAB).astype(np.float32)
    out = {}
    for name, (x0, y0, x1, y1) in BOXES.items():
        patch = cv2.resize(lab[y0:y1, x0:x1], (SIZE, SIZE), interpolation=cv2.INTER_AREA)
        colour = patch.reshape(-1, 3).mean(axis=0) / 100.0
        out[name] = np.concatenate([_hog(patch[..., 0]), colour])
    return out


def descriptor_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Orientation-histogram distance plus 3x the colour distance (Lab / 100)."""
    k = CELL * CELL * 9
    return float(np.linalg.norm(a[:k] - b[:k]) + 3.0 * np.linalg.norm(a[k:] - b[k:]))


def _distances(d: np.ndarray, mem: np.ndarray) -> np.ndarray:
    """:func:`descriptor_distance` of ``d`` to each row of ``mem`` (n, D) at once."""
    k = CELL * CELL * 9
    diff = mem - d
    return np.linalg.norm(diff[:, :k], axis=1) + 3.0 * np.linalg.norm(diff[:, k:], axis=1)


class _Part:
    """A ring buffer of remembered descriptors (with their frames) and accepted distances."""

    def __init__(self, memory: int, history: int):
        self.desc = np.zeros((memory, CELL * CELL * 9 + 3))
        self.frames = np.full(memory, -(10**9))
        self.n = 0  # descriptors stored so far (the buffer holds min(n, memory))
        self.dists: deque = deque(maxlen=history)

    def remember(self, frame: int, d: np.ndarray) -> None:
        # The first KEEP descriptors (the track's start) stay; later ones replace each other.
        m = len(self.frames)
        i = self.n if self.n < m else KEEP + (self.n - KEEP) % (m - KEEP)
        self.desc[i], self.frames[i] = d, frame
        self.n += 1

    def distances(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances of ``d`` to the stored descriptors, and their frames."""
        m = min(self.n, len(self.frames))
        return _distances(d, self.desc[:m]), self.frames[:m]


class RegionAppearance:
    """One track's memory of how its face parts look, and the per-point confidence.

    A part's distance ``d`` (to its nearest remembered descriptor) is divided by the part's
    typical distance (the median over its accepted frames, at least ``typical_floor``):
    ``r = d / typical``. A change that touches the whole face (a nod, motion blur, a light
    switched on) raises every part's ``r``, so each is divided again by the median ``r``
    over the parts (when above 1): ``q = r / max(median r, 1)``. The score is 1 up to
    ``q = low`` and falls linearly to 0 at ``high`` (the eyes and brows allow more, for blinks and raised brows). On
    the bundled GRID clip a talking mouth reaches ``q`` of about 1.6 and a cheek patch over
    the mouth 4-6.

    Parameters
    ----------
    warmup : int
        The first this many frames of a track are trusted (they build the memory).
    skip : int
        A frame is compared with remembered frames at least this many frames older.
    low, high : float
        The score's ramp in ``q`` (see above); ``eye_low``, ``eye_high`` for the eyes and
        brows (a blink or raised brows reach ``q`` of 2-3.5 on the GRID clip).
    typical_floor : float
        The smallest typical distance a part is given (a still face's spread is tiny).
    memory : int
        Descriptors remembered per part.
    """

    def __init__(
        self,
        warmup: int = 8,
        skip: int = 5,
        low: float = 2.5,
        high: float = 3.5,
        eye_low: float = 4.0,
        eye_high: float = 5.5,
        typical_floor: float = 0.12,
        memory: int = 40,
    ):
        self.warmup, self.skip = int(warmup), int(skip)
        self.ramp = (float(low), float(high))
        self.eye_ramp = (float(eye_low), float(eye_high))
        self.typical_floor = float(typical_floor)
        self.parts = {name: _Part(memory, 200) for name in PARTS}
        self.frame = -1
        self.last_scores: dict[str, float] = {}
        self.last_q: dict[str, float] = {}

    def _ramp(self, name: str) -> tuple[float, float]:
        return self.eye_ramp if name.startswith(("eye", "brow")) else self.ramp

    def update(self, frame: np.ndarray, points: np.ndarray, confidence: float) -> np.ndarray:
        """Score this frame's parts; returns (68,) per-point confidence, at most
        ``confidence`` (the frame's), in [0, 1]. Call once per frame of the track."""
        self.frame += 1
        out = np.full(68, float(confidence))
        pts = np.asarray(points, dtype=np.float64)
        if confidence <= 0 or not np.isfinite(pts).all():
            return out
        desc = part_descriptors(frame, pts)
        dist, ratio, near = {}, {}, {}
        for name, d in desc.items():
            part = self.parts[name]
            all_d, frames = part.distances(d)
            near[name] = float(all_d.min()) if len(all_d) else 1e9
            old = all_d[self.frame - frames >= self.skip]
            if len(old):
                dist[name] = float(old.min())
                typ = float(np.median(part.dists)) if len(part.dists) >= 3 else dist[name]
                ratio[name] = dist[name] / max(typ, self.typical_floor)
        trust = self.frame < self.warmup or len(ratio) < len(desc)
        g = max(float(np.median(list(ratio.values()))), 1.0) if ratio else 1.0
        for name, d in desc.items():
            part = self.parts[name]
            score = 1.0
            if not trust:
                lo, hi = self._ramp(name)
                self.last_q[name] = ratio[name] / g
                score = float(np.clip((hi - ratio[name] / g) / (hi - lo), 0.0, 1.0))
            self.last_scores[name] = score
            out[list(PARTS[name])] = min(confidence, score)
            # Learn only from frames that look like the part on their own (not only after
            # a whole-face change was divided out), so an occluder is never learnt.
            raw_ok = trust or ratio[name] < self._ramp(name)[0]
            if score >= 0.8 and confidence >= 0.5 and raw_ok:
                if name in dist:
                    part.dists.append(dist[name])
                if near[name] > 0.05:  # keep variety, not copies of a still face
                    part.remember(self.frame, d)
        return out
