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
SIZE = 24  # a part's box is resampled to SIZE x SIZE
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


NAMES = tuple(PARTS)
_NP = len(NAMES)
_K = CELL * CELL * 9  # orientation-histogram length
DIM = _K + 3  # a part's descriptor length
_BOX = np.array([BOXES[n] for n in NAMES])  # (P, 4) x0, y0, x1, y1
_MAXPTS = max(len(i) for i in PARTS.values())
# Each part's points padded to _MAXPTS (the padding repeats the first point, masked out).
_PIDX = np.array([list(i) + [i[0]] * (_MAXPTS - len(i)) for i in PARTS.values()])
_PMASK = np.array([[1.0] * len(i) + [0.0] * (_MAXPTS - len(i)) for i in PARTS.values()])
_NPTS = _PMASK.sum(axis=1)
_PART_OF = np.empty(68, dtype=np.int64)  # point -> its part
for _j, _i in enumerate(PARTS.values()):
    _PART_OF[list(_i)] = _j
_CELL_OF = (np.arange(SIZE) // (SIZE // CELL))[:, None] * CELL + (np.arange(SIZE) // (SIZE // CELL))
_CELL_OF = (_CELL_OF * 9).ravel()


def _hogs(patches: np.ndarray) -> np.ndarray:
    """(P, SIZE, SIZE) float gray patches -> (P, CELL*CELL*9) orientation histograms, 9
    unsigned bins over CELL x CELL cells, each row of unit norm (clipped at 0.2, HOG-style)."""
    gx = np.zeros_like(patches)
    gy = np.zeros_like(patches)
    gx[:, :, 1:-1] = patches[:, :, 2:] - patches[:, :, :-2]
    gy[:, 1:-1, :] = patches[:, 2:, :] - patches[:, :-2, :]
    mag = np.sqrt(gx * gx + gy * gy).reshape(len(patches), -1)
    b = np.minimum(((np.arctan2(gy, gx) % np.pi) * (9 / np.pi)).astype(np.int64), 8)
    idx = b.reshape(len(patches), -1) + _CELL_OF + (np.arange(len(patches)) * _K)[:, None]
    h = np.bincount(idx.ravel(), weights=mag.ravel(), minlength=len(patches) * _K)
    h = h.reshape(len(patches), _K)
    n = np.linalg.norm(h, axis=1, keepdims=True)
    h = np.minimum(h / np.maximum(n, 1e-6), 0.2)
    return h / np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-6)


def canonical_similarity(points: np.ndarray) -> np.ndarray:
    """(2, 3) similarity taking the face's ``ANCHOR`` points onto the canonical frame."""
    src = np.asarray(points, dtype=np.float64)[list(ANCHOR)]
    return fit_similarity(src, _CANON_PTS[list(ANCHOR)])


def _describe(frame: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, float]:
    """(P, DIM) part descriptors (rows in :data:`NAMES` order) and the lip contrast of the
    face that ``m`` maps to the canonical frame (see :func:`part_descriptors`,
    :func:`lip_contrast`)."""
    frame = np.asarray(frame)
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    canon = cv2.warpAffine(
        np.ascontiguousarray(frame[..., :3]), m, (CANON, CANON), flags=cv2.INTER_LINEAR
    )
    lab = cv2.cvtColor(canon, cv2.COLOR_BGR2LAB)
    light = np.ascontiguousarray(lab[..., 0])
    patches = np.stack(
        [cv2.resize(light[y0:y1, x0:x1], (SIZE, SIZE), interpolation=cv2.INTER_AREA)
         for x0, y0, x1, y1 in _BOX]
    ).astype(np.float32)  # fmt: skip
    ii = cv2.integral(lab)  # (CANON + 1, CANON + 1, 3) box sums
    x0, y0, x1, y1 = _BOX.T
    sums = ii[y1, x1] - ii[y0, x1] - ii[y1, x0] + ii[y0, x0]
    colour = sums / (((x1 - x0) * (y1 - y0))[:, None] * 100.0)
    a = lab[..., 1]
    mx0, my0, mx1, my1 = BOXES["mouth"]
    cheeks = [a[b[1] : b[3], b[0] : b[2]].ravel() for b in (BOXES["jaw_right"], BOXES["jaw_left"])]
    lips = float(np.percentile(a[my0:my1, mx0:mx1], 90)) - float(np.median(np.concatenate(cheeks)))
    return np.hstack([_hogs(patches), colour]), lips


def part_descriptors(frame: np.ndarray, points: np.ndarray, m=None) -> dict[str, np.ndarray]:
    """Per part, the (DIM,) descriptor of the face in ``frame`` whose 68 points are
    ``points``: orientation histogram, then the mean L, a, b divided by 100. ``m`` is
    :func:`canonical_similarity` of the points when already known."""
    d = _describe(frame, canonical_similarity(points) if m is None else m)[0]
    return dict(zip(NAMES, d, strict=True))


def lip_contrast(frame: np.ndarray, points: np.ndarray) -> float:
    """How much redder the mouth box is than the cheeks: the 90th percentile of Lab a* in
    the canonical mouth box minus the median a* of the two cheek (jaw) boxes. 8-22 on the
    shared clips' faces; a patch of skin over the mouth takes it to 0-13, under 0.6 times
    the track's own median in most covered frames measured (``tssw bench tracking``)."""
    return _describe(frame, canonical_similarity(points))[1]


def descriptor_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Orientation-histogram distance plus 3x the colour distance (Lab / 100)."""
    return float(np.linalg.norm(a[:_K] - b[:_K]) + 3.0 * np.linalg.norm(a[_K:] - b[_K:]))


class RegionAppearance:
    """One track's memory of how its face parts look, and the per-point confidence.

    A part's distance ``d`` is to the nearest remembered descriptor of a frame where the
    part had about the same shape (its points in the canonical frame within ``shape_tau``);
    it is divided by the part's typical distance (the median over its accepted frames, at
    least ``typical_floor``): ``r = d / typical``. A change that touches the whole face (a
    nod, motion blur, a light switched on) raises every part's ``r``, so each is divided
    again by the median ``r`` over the parts (when above 1): ``q = r / max(median r, 1)``.
    The score is 1 up to ``q = low`` and falls linearly to 0 at ``high`` (the eyes and brows
    allow more, for blinks and raised brows). A part whose shape was never seen is trusted
    and remembered. The mouth's score is also at most its lip score: the lip contrast
    (:func:`lip_contrast`) over the track's median, 0 at ``lip_ramp[0]``, 1 at
    ``lip_ramp[1]``: fingers, a cup or a microphone hide the lips' red whatever the mouth's
    shape. Measured by ``tssw bench tracking``.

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
        Descriptors remembered per part; when full, a new one replaces the remembered one
        of the most similar shape (the first ``KEEP`` stay).
    shape_tau : float
        RMS distance of a part's canonical points (pixels, 64 between the outer eye
        corners) under which two frames count as the same shape.
    lip_ramp : (float, float)
        See above.
    lip_min : float
        Tracks whose median lip contrast is below this do not use the lip cue (pale lips,
        a grey picture).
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
        memory: int = 32,
        shape_tau: float = 3.0,
        lip_ramp: tuple[float, float] = (0.5, 0.7),
        lip_min: float = 4.0,
    ):
        self.warmup, self.skip = int(warmup), int(skip)
        eyes = np.array([n.startswith(("eye", "brow")) for n in NAMES])
        self.lo = np.where(eyes, float(eye_low), float(low))
        self.hi = np.where(eyes, float(eye_high), float(high))
        self.typical_floor = float(typical_floor)
        self.shape_tau = float(shape_tau)
        self.lip_ramp = (float(lip_ramp[0]), float(lip_ramp[1]))
        self.lip_min = float(lip_min)
        m = int(memory)
        self.desc = np.zeros((_NP, m, DIM))
        self.shape = np.zeros((_NP, m, _MAXPTS, 2))
        self.frames = np.full((_NP, m), -(10**9))
        self.count = np.zeros(_NP, dtype=np.int64)
        self.dists = [deque(maxlen=200) for _ in NAMES]
        self.lips: deque = deque(maxlen=200)
        self._typ = np.full(_NP, np.nan)
        self._typ_lips = np.nan
        self.frame = -1
        self.last_scores: dict[str, float] = {}
        self.last_q: dict[str, float] = {}
        self.last_lips = float("nan")

    def _typicals(self) -> None:
        """Refresh the medians (every few frames: they move slowly)."""
        self._typ = np.array([np.median(d) if len(d) >= 3 else np.nan for d in self.dists])
        self._typ_lips = float(np.median(self.lips)) if len(self.lips) >= 3 else np.nan

    def update(self, frame: np.ndarray, points: np.ndarray, confidence: float) -> np.ndarray:
        """Score this frame's parts; returns (68,) per-point confidence, at most
        ``confidence`` (the frame's), in [0, 1]. Call once per frame of the track."""
        self.frame += 1
        out = np.full(68, float(confidence))
        pts = np.asarray(points, dtype=np.float64)
        if confidence <= 0 or not np.isfinite(pts).all():
            return out
        if self.frame % 8 == 0 or self.frame < self.warmup + 8:
            self._typicals()
        m = canonical_similarity(pts)
        canon = pts @ m[:, :2].T + m[:, 2]
        shape = canon[_PIDX]  # (P, MAXPTS, 2)
        desc, lips = _describe(frame, m)
        mm = self.desc.shape[1]
        valid = np.arange(mm)[None, :] < self.count[:, None]  # (P, M)
        diff = self.desc - desc[:, None, :]
        app = np.linalg.norm(diff[..., :_K], axis=2) + 3.0 * np.linalg.norm(diff[..., _K:], axis=2)
        sq = ((self.shape - shape[:, None]) ** 2).sum(axis=3)  # (P, M, MAXPTS)
        sh = np.sqrt((sq * _PMASK[:, None, :]).sum(axis=2) / _NPTS[:, None])
        ok = valid & (self.frame - self.frames >= self.skip) & (sh < self.shape_tau)
        has = ok.any(axis=1)
        dist = np.where(ok, app, np.inf).min(axis=1)
        near = np.where(valid, app, np.inf).min(axis=1)
        near_shape = np.where(valid, sh, np.inf).min(axis=1)
        typ = np.where(np.isfinite(self._typ), self._typ, np.where(has, dist, 1.0))
        ratio = np.where(has, dist / np.maximum(typ, self.typical_floor), 0.0)
        trust = self.frame < self.warmup
        g = max(float(np.median(ratio[has])), 1.0) if has.sum() >= 5 else 1.0
        q = ratio / g
        score = np.where(has & (not trust), np.clip((self.hi - q) / (self.hi - self.lo), 0, 1), 1.0)
        j = NAMES.index("mouth")
        if not trust and np.isfinite(self._typ_lips) and self._typ_lips >= self.lip_min:
            lo, hi = self.lip_ramp
            score[j] = min(score[j], float(np.clip((lips / self._typ_lips - lo) / (hi - lo), 0, 1)))
        self.last_scores = dict(zip(NAMES, score.tolist(), strict=True))
        self.last_q = {n: float(v) for n, v, h in zip(NAMES, q, has, strict=True) if h}
        self.last_lips = lips
        out = np.minimum(out, score[_PART_OF])
        # Learn only from frames that look like the part on their own (not only after a
        # whole-face change was divided out), so an occluder is never learnt.
        learn = (score >= 0.8) & (~has | (ratio < self.lo)) & (confidence >= 0.5)
        for i in np.flatnonzero(learn):
            if has[i]:
                self.dists[i].append(float(dist[i]))
            if near[i] > 0.15 or near_shape[i] >= 0.5 * self.shape_tau:
                self._remember(i, desc[i], shape[i], sh[i])
        if learn[j]:
            self.lips.append(lips)
        return out

    def _remember(self, i: int, d: np.ndarray, shape: np.ndarray, sh: np.ndarray) -> None:
        # When full, replace the entry of the most similar shape (never one of the first
        # KEEP): the memory keeps the variety of shapes the track has shown.
        m = self.desc.shape[1]
        if self.count[i] < m:
            k = int(self.count[i])
            self.count[i] += 1
        else:
            k = KEEP + int(np.argmin(sh[KEEP:]))
        self.desc[i, k], self.shape[i, k], self.frames[i, k] = d, shape, self.frame
