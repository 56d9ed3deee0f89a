"""Follow faces through a video: detect now and then, track with the previous landmarks.

Per frame, each live track fits the shape predictor in a box placed from its previous
points (the box the detector gave at the track's start, carried by the centre and size of
the ``STABLE`` points), then scores the fit (:mod:`tssw.landmarks.confidence`). The full
detector (on a downscaled copy) runs only when a fit degrades below ``min_confidence``,
when no face is being tracked, or every ``every`` frames to pick up new faces. A frame
where the chosen face is not found yields all-NaN points with confidence 0: never an
exception, never a skipped frame.

Several faces become separate tracks. Ids are given in order of size at the detection
that found them, so track 0 is the largest face of the first frame with a face: the
default. A face that is lost and found again near where it was lost gets its old id back;
so does a face found anywhere when it is the only face and no face was being tracked
(one person leaving the frame and coming back elsewhere).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from tssw.errors import Cancelled
from tssw.landmarks import confidence as conf
from tssw.landmarks.detector import DlibDetector, box_iou, to_gray
from tssw.landmarks.filters import OneEuroFilter
from tssw.landmarks.layout import STABLE
from tssw.landmarks.similarity import fit_similarity

NAN68 = np.full((68, 2), np.nan)
NAN68.setflags(write=False)


@dataclass
class TrackResult:
    """The tracker's answer for one frame.

    Attributes
    ----------
    index : int
        Frame index (0-based, in the order frames were given).
    points : (68, 2) float array
        The chosen track's landmarks, ``(x, y)`` pixels; all NaN when it is not in the frame.
    confidence : float
        In [0, 1], 0 when there is no face (see :mod:`tssw.landmarks.confidence`).
    track_id : int
        The chosen track's id, -1 when no face was found for it in this frame.
    detected : bool
        True when the full detector ran on this frame and confirmed or (re)started the track.
    faces : dict
        Every track present in this frame: ``{track_id: (68, 2) points}`` (unfiltered).
    """

    index: int
    points: np.ndarray
    confidence: float
    track_id: int
    detected: bool
    faces: dict = field(default_factory=dict)


def _anchor(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and RMS radius of the STABLE points: the frame a track's box is tied to."""
    s = points[list(STABLE)]
    c = s.mean(axis=0)
    return c, float(np.sqrt(((s - c) ** 2).sum(axis=1).mean()))


class _Track:
    def __init__(self, track_id: int, face, confidence: float):
        self.id = track_id
        self.calibrate(face.points, face.bbox)
        self.points = face.points
        self.confidence = confidence
        self.center = _anchor(face.points)[0]  # where it was last seen with confidence
        self.detected = False
        self.last_box = None

    def calibrate(self, points, bbox) -> None:
        # The detector's box in units of the STABLE frame: lets a box be rebuilt from points
        # in the place the shape predictor was trained to expect it.
        c, r = _anchor(points)
        self.box_rel = (np.asarray(bbox, dtype=np.float64) - np.r_[c, c]) / r

    def box(self) -> tuple[float, float, float, float]:
        c, r = _anchor(self.points)
        return tuple(np.r_[c, c] + r * self.box_rel)


class FaceTracker:
    """Track faces through a sequence of frames.

    Parameters
    ----------
    detector : DlibDetector or None
        Shared detector (a new one with default settings when None).
    every : int
        Run the full detector at least every this many frames (>= 1).
    track : int or None
        Track id to report: None or 0 is the largest face of the first frame with a face.
    min_confidence : float
        A tracked fit below this confidence triggers a detection on that frame; if the
        detector cannot confirm it, the face counts as lost in that frame.
    filter : OneEuroFilter, dict or None
        Optional temporal filter on the reported points (a dict gives OneEuroFilter
        keyword arguments). None (the default) reports the raw fits.
    fps : float
        Frame rate, for the filter's time step.
    max_faces : int
        Detections beyond the largest ``max_faces`` are ignored (tracking cost grows with it).
    deadband : float
        The box placed from the previous points is kept unchanged while it moves less than
        this fraction of its size: on a still face the predictor then sees the same box
        and the points stop feeding their own noise back (about 10-20% less jitter on the
        webcam clips). 0 moves the box every frame.
    """

    def __init__(
        self,
        detector: DlibDetector | None = None,
        every: int = 30,
        track: int | None = None,
        min_confidence: float = 0.3,
        filter: OneEuroFilter | dict | None = None,
        fps: float = 25.0,
        max_faces: int = 4,
        deadband: float = 0.03,
    ):
        if int(every) < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        if track is not None and int(track) < 0:
            raise ValueError(f"track must be >= 0, got {track}")
        if not 0.0 <= min_confidence < 1.0:
            raise ValueError("min_confidence must be in [0, 1)")
        self.detector = detector or DlibDetector()
        self.every = int(every)
        self.track_id = 0 if track is None else int(track)
        self.min_confidence = float(min_confidence)
        if isinstance(filter, dict):
            filter = OneEuroFilter(fps, **filter)
        self.filter = filter
        self.max_faces = int(max_faces)
        self.deadband = float(deadband)
        self.stats = {"frames": 0, "detections": 0, "lost_frames": 0}

    # -- one frame -----------------------------------------------------------------------
    def _follow(self, gray, tr: _Track) -> None:
        box = np.asarray(tr.box())
        if not np.all(np.isfinite(box)) or box[2] - box[0] < 8:
            tr.confidence = 0.0
            return
        size = box[2] - box[0]
        if tr.last_box is not None and np.abs(box - tr.last_box).max() < self.deadband * size:
            box = tr.last_box
        tr.last_box = box
        pts, p = self.detector.fit(gray, box)
        tr.points = pts
        c, r = _anchor(pts)
        box = tuple(np.r_[c, c] + r * tr.box_rel)
        tr.confidence = conf.combine(p, self.detector.face_score(gray, box))
        if tr.confidence >= self.min_confidence:
            tr.center = c

    @staticmethod
    def _lose(tr: _Track, live: list, lost: dict) -> None:
        lost.pop(tr.id, None)  # re-insert: dict order is the order of loss
        lost[tr.id] = tr.center
        live.remove(tr)

    def _detect(self, gray, live: list[_Track], lost: dict, next_id: list[int]):
        faces = self.detector.detect(gray)[: self.max_faces]
        self.stats["detections"] += 1
        unmatched = list(faces)
        for tr in sorted(live, key=lambda t: -t.confidence):
            if not unmatched:
                break
            box = tr.box()
            best = max(unmatched, key=lambda f: box_iou(f.bbox, box))
            if box_iou(best.bbox, box) < 0.3:
                continue
            unmatched.remove(best)
            tr.detected = True
            if tr.confidence < self.min_confidence:  # the tracked fit failed: restart it
                tr.points = best.points
                tr.calibrate(best.points, best.bbox)
                tr.confidence = conf.combine(conf.shape_plausibility(best.points), best.score)
                tr.center = _anchor(best.points)[0]
        # Tracks whose fit failed and that no detection confirmed are lost now, before the
        # new detections are named, so a face that jumped (a cut, a fast move) can take its
        # old id back instead of starting a new track.
        for tr in [t for t in live if t.confidence < self.min_confidence]:
            self._lose(tr, live, lost)
        alone = not live  # nobody is tracked: a single returning face is the lost one
        for face in unmatched:
            c = 0.5 * (np.asarray(face.bbox[:2]) + face.bbox[2:])
            size = face.bbox[2] - face.bbox[0]
            old = min(lost, key=lambda k: np.linalg.norm(lost[k] - c), default=None)
            if old is not None and np.linalg.norm(lost[old] - c) < 0.75 * size:
                tid = old
                del lost[old]
            elif alone and len(faces) == 1 and lost:
                tid = next(reversed(lost))  # the most recently lost track
                del lost[tid]
            else:
                tid = next_id[0]
                next_id[0] += 1
            tr = _Track(tid, face, conf.combine(conf.shape_plausibility(face.points), face.score))
            tr.detected = True
            live.append(tr)

    def track(
        self,
        frames: Iterable[np.ndarray],
        progress: Callable[[int, int | None], None] | None = None,
        cancel=None,
        total: int | None = None,
    ) -> Iterator[TrackResult]:
        """Yield one :class:`TrackResult` per frame, in order.

        Parameters
        ----------
        frames : iterable of (H, W, 3) uint8 BGR (or (H, W) uint8 gray) frames
        progress : callable(done, total) or None
        cancel : object with ``is_set()`` or None; when set, raises :class:`Cancelled`
        total : int or None, the frame count passed to ``progress``
        """
        live: list[_Track] = []
        lost: dict[int, np.ndarray] = {}  # id -> centre where it was last seen
        next_id = [0]
        last_detection = -(10**9)
        self.stats = {"frames": 0, "detections": 0, "lost_frames": 0}
        if self.filter is not None:
            self.filter.reset()
        for index, frame in enumerate(frames):
            if cancel is not None and cancel.is_set():
                raise Cancelled("landmark tracking was cancelled")
            gray = to_gray(frame)
            for tr in live:
                tr.detected = False
                self._follow(gray, tr)
            weak = any(t.confidence < self.min_confidence for t in live)
            if not live or weak or index - last_detection >= self.every:
                self._detect(gray, live, lost, next_id)
                last_detection = index
            for tr in [t for t in live if t.confidence < self.min_confidence]:
                self._lose(tr, live, lost)
            yield self._result(index, live)
            if progress is not None:
                progress(index + 1, total)

    def follow(self, frames, points, progress=None, cancel=None, total=None):
        """Re-track forward from hand-corrected points: the editor's landmark drag.

        Parameters
        ----------
        frames : iterable of (H, W, 3) uint8 BGR frames ``k, k+1, ...``: the first is the
            corrected frame (used only to place the predictor's box), the rest are followed.
            Stop the iterable at the next hand-corrected frame.
        points : (68, 2) float, the corrected ``(x, y)`` landmarks of frame ``k``.
        progress, cancel, total : as for :meth:`track`.

        Yields
        ------
        TrackResult for frames ``k+1, k+2, ...`` (``index`` counts from the corrected
        frame: 1 is ``k+1``), each fitted from the previous one's points; it stops at the
        first frame whose fit falls below ``min_confidence`` (that frame is not yielded:
        it keeps its own landmarks). No detector runs after the first frame, so the
        correction carries forward instead of being replaced by a fresh detection.
        """
        return follow_from(self, frames, points, progress, cancel, total)

    def _result(self, index: int, live: list[_Track]) -> TrackResult:
        self.stats["frames"] += 1
        faces = {t.id: t.points.copy() for t in live}
        chosen = next((t for t in live if t.id == self.track_id), None)
        if chosen is None:
            self.stats["lost_frames"] += 1
            if self.filter is not None:
                self.filter.reset()
            return TrackResult(index, NAN68.copy(), 0.0, -1, False, faces)
        pts = chosen.points.copy()
        if self.filter is not None:
            pts = self.filter(pts)
        return TrackResult(index, pts, chosen.confidence, chosen.id, chosen.detected, faces)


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
