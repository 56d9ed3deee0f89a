"""Follow faces through a video: detect now and then, track with the previous landmarks.

Per frame, each live track fits the shape predictor in a box placed from its previous
points (the box the detector gave at the track's start, carried by the centre and size of
the ``STABLE`` points), then scores the fit (:mod:`tssw.landmarks.confidence`). The full
detector (on a downscaled copy) runs when a fit degrades below ``min_confidence``, when no
face is being tracked, every ``every`` frames to pick up new faces, on every
``lost_every``-th frame while the chosen face is lost (so it is re-acquired as soon as it is
back), and at every shot cut (:mod:`tssw.temporal.shots`; no track is carried across a cut).
When the fast scale finds nothing (or not the chosen person), finer scales are searched
(:meth:`DlibDetector.detect_fine`, at most every ``fine_every`` frames), so small faces are
found in large frames. A frame where the chosen face is not found yields all-NaN points
with confidence 0: never an exception, never a skipped frame.

Several faces become separate tracks. Ids are given in order of size at the detection
that found them, so track 0 is the largest face of the first frame with a face: the
default. Identity decides who a returning face is (:mod:`tssw.temporal.identity`): the
chosen track's descriptor is taken when it starts and checked at (re)detections, so a lost
chosen face gets its id back wherever it reappears, and another face (a person, an inset
picture, a poster) never takes it, not even by drifting the tracked box onto itself. Faces
the identity model cannot place fall back on position: a face found near where a track was
lost gets its id back, and so does a single face found anywhere when no face was being
tracked. Each frame of the chosen track also gets a per-point confidence that drops where a
region of the face is covered (:mod:`tssw.landmarks.occlusion`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

import numpy as np

from tssw.errors import Cancelled
from tssw.landmarks import confidence as conf
from tssw.landmarks.detector import DlibDetector, box_iou, to_gray
from tssw.landmarks.filters import OneEuroFilter
from tssw.landmarks.layout import STABLE
from tssw.landmarks.occlusion import RegionAppearance
from tssw.landmarks.track_result import TrackResult
from tssw.temporal import identity as ident
from tssw.temporal.shots import ShotDetector

#: Lost tracks remembered (for their ids to come back), at most.
MAX_LOST = 32

NAN68 = np.full((68, 2), np.nan)
NAN68.setflags(write=False)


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
        self.gallery = ident.Gallery()  # identity descriptors (see tssw.temporal.identity)
        self.verified = -(10**9)  # frame of the last identity check
        self.appearance = None  # per-region appearance model (chosen track only)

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
    lost_every : int
        While the chosen face is lost, the detector runs every this many frames (>= 1).
    fine_every : int
        The finer-scale search (:meth:`DlibDetector.detect_fine`) runs at most every this
        many frames (up to 4 times that after searches that found nothing), when the fast
        scale finds nothing while no face is tracked, or finds no face of the chosen person
        while that person is lost.
    min_face : float
        Smallest face, in frame pixels, the finer-scale search looks for.
    identity : bool
        Keep the chosen face by its identity descriptor (:mod:`tssw.temporal.identity`).
        False: by position only (the behaviour before identity).
    cuts : bool
        Detect shot cuts and restart every track at one.
    occlusion : bool
        Compute the per-point confidence of the chosen track (:mod:`tssw.landmarks.occlusion`);
        False reports the frame's confidence for every point.
    fine : bool
        Search finer scales when the fast one misses (False: the fast scale only).

    Identity costs one descriptor when a track starts, one per face that appears while a
    known track is lost, and one to check the chosen track: at a detection that restarts
    its fit (at most every 3 frames), at a periodic detection that finds another face
    (at most every ``every`` frames), and otherwise every ``10 * every`` frames.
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
        lost_every: int = 1,
        fine_every: int = 5,
        min_face: float = 60.0,
        identity: bool = True,
        cuts: bool = True,
        occlusion: bool = True,
        fine: bool = True,
    ):
        if int(every) < 1 or int(lost_every) < 1 or int(fine_every) < 1:
            raise ValueError(f"every, lost_every and fine_every must be >= 1, got {every}")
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
        self.lost_every = int(lost_every)
        self.fine_every = int(fine_every)
        self.min_face = float(min_face)
        self.identity = bool(identity)
        self.cuts = bool(cuts)
        self.occlusion = bool(occlusion)
        self.fine = bool(fine)
        self._reset_stats()

    def _reset_stats(self) -> None:
        #: frames, detections (fast scans), fine_searches, lost_frames (chosen face absent),
        #: reacquisitions (chosen face back after a loss), cuts (frames starting a shot),
        #: descriptors (identity computations), refused (detections of another person
        #: refused as the chosen face).
        self.stats = {
            "frames": 0,
            "detections": 0,
            "fine_searches": 0,
            "lost_frames": 0,
            "reacquisitions": 0,
            "cuts": [],
            "descriptors": 0,
            "refused": 0,
        }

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

    def _lose(self, tr: _Track, live: list, lost: dict) -> None:
        lost.pop(tr.id, None)  # re-insert: dict order is the order of loss
        lost[tr.id] = tr
        live.remove(tr)
        # Remember a bounded number of lost faces (a crowd passing by): the oldest go
        # first, never the chosen one.
        for k in [k for k in lost if k != self.track_id][: max(len(lost) - MAX_LOST, 0)]:
            del lost[k]

    def _descriptor(self, frame, index: int, face) -> np.ndarray:
        """The face's identity descriptor; reused for the same box within a few frames
        (a poster or an inset re-detected while the chosen face is lost costs one)."""
        for k, box, d in self._desc_cache:
            if index - k <= 10 and box_iou(box, face.bbox) > 0.7:
                return d
        d = ident.face_descriptor(frame, face.points)
        self.stats["descriptors"] += 1
        self._desc_cache = [e for e in self._desc_cache if index - e[0] <= 10][-7:]
        self._desc_cache.append((index, face.bbox, d))
        return d

    def _chosen_lost(self, strong, live, lost) -> _Track | None:
        """The chosen track when it is lost (or its fit is failing) and has an identity to
        look for."""
        if any(t.id == self.track_id for t in strong):
            return None
        tr = next((t for t in live if t.id == self.track_id), None) or lost.get(self.track_id)
        return tr if tr is not None and tr.gallery else None

    @staticmethod
    def _free(faces, tracks) -> list:
        """Detections that no given track's box overlaps: candidates for a returning face."""
        boxes = [t.box() for t in tracks]
        return [f for f in faces if all(box_iou(f.bbox, b) < 0.3 for b in boxes)]

    def _search(self, gray, frame, index: int, live, lost) -> list:
        """Fast detection, then the finer scales when it missed what is being looked for.

        The finer search runs when the fast scale found nothing while no fit is holding, or
        found no face of the chosen person while that person is lost. A search that finds
        nothing doubles the wait before the next (``fine_every`` up to 4 times that), so a
        long stretch without a face stays cheap in large frames.
        """
        faces = self.detector.detect(gray)[: self.max_faces]
        self.stats["detections"] += 1
        if not self.fine or index - self._last_fine < self._fine_wait:
            return faces
        strong = [t for t in live if t.confidence >= self.min_confidence]
        chosen = self._chosen_lost(strong, live, lost) if self.identity else None
        others = [t for t in strong if t.id != self.track_id]

        def has_chosen(fs):
            return any(
                chosen.gallery.distance(self._descriptor(frame, index, f)) < ident.SAME_PERSON
                for f in self._free(fs, others)
            )

        if not faces and not strong:
            accept = has_chosen if chosen is not None else None
        elif chosen is not None and not has_chosen(faces):
            accept = has_chosen
        else:
            return faces
        self._last_fine = index
        self.stats["fine_searches"] += 1
        fine = self.detector.detect_fine(gray, self.min_face, accept=accept)[: self.max_faces]
        found = fine and (accept is None or accept(fine))
        self._fine_wait = (
            self.fine_every if found else min(2 * self._fine_wait, 4 * self.fine_every)
        )
        return fine if fine else faces

    def _verify(self, frame, index: int, tr: _Track, face, restarted: bool, crowd: bool) -> bool:
        """False when the chosen track's detection is someone else (the track is lost)."""
        if not self.identity or tr.id != self.track_id or not tr.gallery:
            return True
        wait = 3 if restarted else self.every if crowd else 10 * self.every
        if index - tr.verified < wait:
            return True
        tr.verified = index
        d = self._descriptor(frame, index, face)
        if tr.gallery.distance(d) > ident.SAME_PERSON_NEAR:
            self.stats["refused"] += 1
            return False
        tr.gallery.add(d)
        return True

    def _detect(self, gray, frame, index: int, live: list[_Track], lost: dict, next_id: list[int]):
        faces = self._search(gray, frame, index, live, lost)
        unmatched = list(faces)
        for tr in sorted(live, key=lambda t: -t.confidence):
            if not unmatched:
                break
            box = tr.box()
            best = max(unmatched, key=lambda f: box_iou(f.bbox, box))
            if box_iou(best.bbox, box) < 0.3:
                continue
            restart = tr.confidence < self.min_confidence
            if not self._verify(frame, index, tr, best, restart, len(faces) > 1):
                tr.confidence = 0.0  # someone else is there now: the chosen face is lost
                continue
            unmatched.remove(best)
            tr.detected = True
            if restart:  # the tracked fit failed: restart it
                tr.points = best.points
                tr.calibrate(best.points, best.bbox)
                tr.confidence = conf.combine(conf.shape_plausibility(best.points), best.score)
                tr.center = _anchor(best.points)[0]
                tr.last_box = None
        # Tracks whose fit failed and that no detection confirmed are lost now, before the
        # new detections are named, so a face that jumped (a cut, a fast move) can take its
        # old id back instead of starting a new track.
        for tr in [t for t in live if t.confidence < self.min_confidence]:
            self._lose(tr, live, lost)
        alone = not live  # nobody is tracked: a single returning face is the lost one
        for face in unmatched:
            tid, desc = self._name(frame, index, face, lost, alone and len(faces) == 1)
            if tid is None:
                tid = next_id[0]
                next_id[0] += 1
            old = lost.pop(tid, None)
            tr = _Track(tid, face, conf.combine(conf.shape_plausibility(face.points), face.score))
            tr.detected = True
            if old is not None:
                tr.gallery, tr.appearance = old.gallery, old.appearance
            if self.identity and tid == self.track_id:
                tr.gallery.stats = self.stats
                if desc is not None:
                    tr.gallery.add(desc)
                elif not tr.gallery:  # the chosen track starts: who it is, computed when asked
                    tr.gallery.defer(frame, face.points)
                tr.verified = index
            live.append(tr)

    def _name(self, frame, index: int, face, lost: dict, single: bool):
        """The lost track id a new detection continues (None: a new track), and the face's
        descriptor when one was computed."""
        c = 0.5 * (np.asarray(face.bbox[:2]) + face.bbox[2:])
        size = face.bbox[2] - face.bbox[0]

        def near(k):
            return np.linalg.norm(lost[k].center - c) < 0.75 * size

        desc = None
        known = [k for k, t in lost.items() if t.gallery] if self.identity else []
        if known:
            desc = self._descriptor(frame, index, face)
            dist = {k: lost[k].gallery.distance(desc) for k in known}
            k = min(dist, key=dist.get)
            if dist[k] < ident.SAME_PERSON or (dist[k] < ident.SAME_PERSON_NEAR and near(k)):
                return k, desc
        # Tracks without an identity are named by position, as before identity existed.
        anon = [k for k in lost if k not in known]
        old = min(anon, key=lambda k: np.linalg.norm(lost[k].center - c), default=None)
        if old is not None and near(old):
            return old, desc
        if single and anon and not known:
            return anon[-1], desc  # the most recently lost track
        return None, desc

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
        lost: dict[int, _Track] = {}  # id -> the track as it was last seen
        next_id = [0]
        last_detection = -(10**9)
        self._last_fine = -(10**9)
        self._fine_wait = self.fine_every
        self._desc_cache = []
        self._seen = self._present = False
        shots = ShotDetector() if self.cuts else None
        self._reset_stats()
        if self.filter is not None:
            self.filter.reset()
        for index, frame in enumerate(frames):
            if cancel is not None and cancel.is_set():
                raise Cancelled("landmark tracking was cancelled")
            gray = to_gray(frame)
            cut = shots is not None and shots.update(frame)
            if cut:  # a new shot: nothing carries over but who the faces are
                self.stats["cuts"].append(index)
                for tr in list(live):
                    tr.appearance = None
                    self._lose(tr, live, lost)
                for tr in lost.values():
                    tr.appearance = None
            for tr in live:
                tr.detected = False
                self._follow(gray, tr)
            weak = any(t.confidence < self.min_confidence for t in live)
            chosen_live = any(t.id == self.track_id for t in live)
            since = index - last_detection
            if (
                cut
                or not live
                or weak
                or since >= self.every
                or (not chosen_live and since >= self.lost_every)
            ):
                self._detect(gray, frame, index, live, lost, next_id)
                last_detection = index
            for tr in [t for t in live if t.confidence < self.min_confidence]:
                self._lose(tr, live, lost)
            yield self._result(index, live, frame, cut)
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
        from tssw.landmarks.retrack import follow_from

        return follow_from(self, frames, points, progress, cancel, total)

    def _result(self, index: int, live: list[_Track], frame, cut: bool) -> TrackResult:
        self.stats["frames"] += 1
        faces = {t.id: t.points.copy() for t in live}
        chosen = next((t for t in live if t.id == self.track_id), None)
        if chosen is None:
            self.stats["lost_frames"] += 1
            self._present = False
            if self.filter is not None:
                self.filter.reset()
            return TrackResult(index, NAN68.copy(), 0.0, -1, False, faces, np.zeros(68), cut)
        if self._seen and not self._present:
            self.stats["reacquisitions"] += 1
        self._seen = self._present = True
        if self.occlusion:
            if chosen.appearance is None:
                chosen.appearance = RegionAppearance()
            point_conf = chosen.appearance.update(frame, chosen.points, chosen.confidence)
        else:
            point_conf = np.full(68, chosen.confidence)
        pts = chosen.points.copy()
        if self.filter is not None:
            pts = self.filter(pts)
        return TrackResult(
            index, pts, chosen.confidence, chosen.id, chosen.detected, faces, point_conf, cut
        )
