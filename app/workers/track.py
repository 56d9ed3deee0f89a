"""The clip's face track as the engine sees it, one snapshot for the preview, the render
cache and the export, so all three render from the same input as ``tssw render`` does.

``tssw render`` hands :func:`tssw.pipeline.prepare_clip` the tracker's whole
:class:`~tssw.landmarks.sequence.LandmarkSequence`: points, per-frame and per-point
confidence (a covered mouth is bridged, not followed), the frames corrected by hand and
the shot cuts (the smoother never crosses one). :class:`TrackInfo` is that information
taken from the project on the GUI thread; :func:`track_sequence` and :func:`track_clip`
build the sequence and the prepared clip from a preview spec anywhere (worker threads,
the export's child process).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackInfo:
    """Per-frame track data besides the points (read-only arrays).

    Attributes
    ----------
    confidence : (T,) float64 fit confidence in [0, 1] (0 where no face / not analysed).
    point_confidence : (T, 68) float64 in [0, 1].
    corrected : (T,) bool, frames whose landmarks the user corrected.
    cuts : tuple of int, frames (> 0) where a new shot starts.
    """

    confidence: np.ndarray
    point_confidence: np.ndarray
    corrected: np.ndarray
    cuts: tuple = ()

    @classmethod
    def of_project(cls, project) -> TrackInfo:
        """Snapshot the project's track (NaN confidences, never analysed, become 0; a
        frame without per-point values uses its own confidence for every point)."""
        conf = np.nan_to_num(np.asarray(project.confidence, float), nan=0.0)
        pc = np.array(project.point_confidence, float)
        pc = np.where(np.isfinite(pc), pc, conf[:, None])
        corrected = np.zeros(project.frame_count, bool)
        corrected[project.corrected_frames()] = True
        n = project.frame_count
        cuts = tuple(sorted(int(k) for k in project.cuts if 0 < k < n))
        return cls.frozen(conf, pc, corrected, cuts)

    @classmethod
    def frozen(cls, confidence, point_confidence, corrected, cuts=()) -> TrackInfo:
        arrays = [np.array(a) for a in (confidence, point_confidence, corrected)]
        for a in arrays:
            a.setflags(write=False)
        return cls(*arrays, tuple(int(k) for k in cuts))

    @classmethod
    def default(cls, points: np.ndarray, corrected=()) -> TrackInfo:
        """Full confidence wherever a face is (for specs built without a project)."""
        conf = np.isfinite(points).all(axis=(1, 2)).astype(float)
        mask = np.zeros(len(points), bool)
        mask[list(corrected)] = True
        return cls.frozen(conf, np.repeat(conf[:, None], 68, 1), mask)


def spec_track(spec) -> TrackInfo:
    """The spec's :class:`TrackInfo` (a default one when the spec was built without)."""
    track = getattr(spec, "track", None)
    return track if track is not None else TrackInfo.default(spec.points, spec.corrected)


def track_sequence(info, spec, *, identify: bool = False):
    """The :class:`~tssw.landmarks.sequence.LandmarkSequence` of the spec's landmarks (hand
    edits in, forehead points propagated) with its track information. ``identify`` hashes
    the clip's file into the sequence's video identity (for a landmarks file; the in-memory
    uses skip the whole-file read)."""
    from app.workers.engine import clip_forehead
    from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity

    track = spec_track(spec)
    if identify:
        video = VideoIdentity.from_info(info, info.path)
    else:
        from fractions import Fraction

        video = VideoIdentity(name=str(info.path), width=int(info.width),
                              height=int(info.height), frame_count=int(info.frame_count),
                              fps=Fraction(info.fps), content_hash=None)  # fmt: skip
    return LandmarkSequence(
        video=video,
        points=np.array(spec.points),
        confidence=np.array(track.confidence),
        forehead=clip_forehead(spec.points, spec.forehead_anchors),
        corrected=np.array(track.corrected),
        meta={"tool": "tssw-studio"},
        forehead_anchors=sorted(int(t) for t in spec.forehead_anchors),
        point_confidence=np.array(track.point_confidence),
        cuts=list(track.cuts),
    )


#: Prepared clips kept (:func:`track_clip`), the most recently used last.
MEMO_SIZE = 4
_memo: OrderedDict = OrderedDict()
_inflight: dict = {}  # key -> Event set when the thread preparing it is done
_memo_lock = threading.Lock()


def _track_key(spec, info) -> bytes:
    """A digest of everything :func:`track_clip`'s result depends on."""
    h = hashlib.blake2b(digest_size=20)
    track = spec_track(spec)
    weight = spec.edit_weight(len(spec.points))
    for a in (spec.points, track.confidence, track.point_confidence, track.corrected, weight):
        a = np.ascontiguousarray(np.zeros(0) if a is None else a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    anchors = sorted((int(k), np.asarray(v, np.float64).tobytes())
                     for k, v in dict(spec.forehead_anchors or {}).items())  # fmt: skip
    h.update(repr((anchors, track.cuts, spec.method, int(info.height), int(info.width),
                   float(info.fps))).encode())  # fmt: skip
    return h.digest()


def track_clip(spec, info) -> tuple:
    """``(Clip, report)``: the clip the spec's method renders (``tssw.pipeline.prepare_clip``
    on :func:`track_sequence`, the keyframes' weight multiplied in) and the track report
    (frames detected, bridged, faded, lost).

    The preview, the render cache's thread and the curves' warp analysis each ask for it
    after every change of the spec, most of them (a slider, a mode) leaving the track as it
    was: the last :data:`MEMO_SIZE` results are kept by content (their arrays read-only),
    since smoothing a 4,800-frame track takes a second or more each time, and a quit
    waited for the render cache's thread to finish one."""
    from tssw.pipeline import prepare_clip, weighted_clip

    key = _track_key(spec, info)
    while True:  # a hit, or this thread prepares it (a failed owner leaves it to the next)
        with _memo_lock:
            if key in _memo:
                _memo.move_to_end(key)
                clip, report = _memo[key]
                return clip, dict(report)
            busy = _inflight.get(key)  # another thread prepares this very track: wait
            if busy is None:
                busy = _inflight[key] = threading.Event()
                break
        busy.wait()
    try:
        seq = track_sequence(info, spec)
        clip, report = prepare_clip(seq, (info.height, info.width), float(info.fps),
                                    spec.method)  # fmt: skip
        clip = weighted_clip(clip, spec.edit_weight(len(spec.points)))
        for a in (clip.points, clip.forehead, clip.weight):
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        with _memo_lock:
            _memo[key] = (clip, report)
            while len(_memo) > MEMO_SIZE:
                _memo.popitem(last=False)
    finally:
        with _memo_lock:
            if _inflight.get(key) is busy:
                del _inflight[key]
        busy.set()
    return clip, dict(report)
