"""A video's landmark track: :class:`LandmarkSequence` and the identity of its video.

A sequence remembers which video it belongs to (name, size, frame count, exact rate and a
BLAKE3 hash of the whole file), so a landmarks file is never applied to the wrong clip:
:meth:`LandmarkSequence.validate_for` says what does not match.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from tssw.errors import LandmarkError

HASH_BYTES = 1 << 20
_CHUNK = 8 << 20
_memo: dict = {}  # (path, size, mtime_ns, inode) -> digest: a file is hashed once per process


def file_hash(path: str) -> str:
    """``blake3:<hex>`` of the whole file (it streams at GB/s, several threads)."""
    import blake3

    st = os.stat(path)
    memo_key = (os.path.realpath(path), st.st_size, st.st_mtime_ns, st.st_ino)
    if memo_key in _memo:
        return _memo[memo_key]
    h = blake3.blake3(max_threads=blake3.blake3.AUTO)
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    digest = "blake3:" + h.hexdigest()
    _memo[memo_key] = digest
    return digest


def legacy_file_hash(path: str) -> str:
    """The first versions' ``sha256:`` of the size and first MiB (older files carry it)."""
    h = hashlib.sha256()
    h.update(str(os.path.getsize(path)).encode())
    with open(path, "rb") as fh:
        h.update(fh.read(HASH_BYTES))
    return "sha256:" + h.hexdigest()


def same_content(path: str, digest: str) -> bool:
    """True if the file at ``path`` has ``digest`` (either hash kind)."""
    if digest.startswith("sha256:"):
        return legacy_file_hash(path) == digest
    return file_hash(path) == digest


@dataclass(frozen=True)
class VideoIdentity:
    """What a landmarks file knows about its video.

    Attributes
    ----------
    name : str
        File name without folders (the file may move; the content hash travels with it).
    width, height : int
        Frame size in pixels, as decoded.
    frame_count : int
        True number of frames.
    fps : Fraction
        Exact frame rate (e.g. 30000/1001).
    content_hash : str or None
        :func:`file_hash` of the file (``sha256:`` in files of the first versions), None when unknown (e.g. built from frames in memory).
    """

    name: str
    width: int
    height: int
    frame_count: int
    fps: Fraction
    content_hash: str | None = None

    @classmethod
    def from_info(cls, info, path: str | None = None) -> VideoIdentity:
        """Build from a ``tssw.video.VideoInfo``-like object (width, height, fps, frame_count);
        hashes ``path`` (or ``info.path``) when it is a regular file."""
        path = path or getattr(info, "path", None)
        digest = file_hash(path) if path and os.path.isfile(path) else None
        return cls(
            name=os.path.basename(path) if path else "",
            width=int(info.width),
            height=int(info.height),
            frame_count=int(info.frame_count),
            fps=Fraction(info.fps),
            content_hash=digest,
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "frame_count": self.frame_count,
            "fps": f"{self.fps.numerator}/{self.fps.denominator}",
            "content_hash": self.content_hash,
        }

    @classmethod
    def from_dict(cls, d: dict) -> VideoIdentity:
        return cls(
            name=str(d.get("name", "")),
            width=int(d["width"]),
            height=int(d["height"]),
            frame_count=int(d["frame_count"]),
            fps=Fraction(str(d["fps"])),
            content_hash=d.get("content_hash"),
        )


@dataclass
class LandmarkSequence:
    """Per-frame landmarks of one face track in one video.

    Attributes
    ----------
    video : VideoIdentity
    points : (T, 68, 2) float64
        iBUG-68 ``(x, y)`` pixels; NaN rows where there is no face.
    confidence : (T,) float64 in [0, 1]
    track_id : (T,) int64
        The tracker's id of the face in each frame, -1 where none.
    forehead : (T, 7, 2) float64
        Forehead points (NaN where unknown).
    corrected : (T,) bool
        Frames whose points were fixed by hand (they are kept when re-tracking).
    meta : dict
        Free-form provenance (tracker settings, tool version); saved as is.
    forehead_anchors : list of int
        Frames whose forehead points were placed (automatically or by hand); the other
        frames' forehead points follow the latest anchor before them
        (:func:`tssw.landmarks.forehead.propagate_forehead`).
    point_confidence : (T, 68) float64 in [0, 1]
        Per-point confidence, low where a face part is covered
        (:mod:`tssw.landmarks.occlusion`); defaults to each frame's ``confidence``.
    cuts : list of int
        Frames where a new shot starts (frame 0 is never listed).
    """

    video: VideoIdentity
    points: np.ndarray
    confidence: np.ndarray = None
    track_id: np.ndarray = None
    forehead: np.ndarray = None
    corrected: np.ndarray = None
    meta: dict = field(default_factory=dict)
    forehead_anchors: list = field(default_factory=list)
    point_confidence: np.ndarray = None
    cuts: list = field(default_factory=list)

    def __post_init__(self):
        self.points = np.asarray(self.points, dtype=np.float64)
        t = self.points.shape[0] if self.points.ndim == 3 else -1
        if self.points.ndim != 3 or self.points.shape[1:] != (68, 2):
            raise LandmarkError(f"points must be (T, 68, 2), got {self.points.shape}")
        ok = np.isfinite(self.points).all(axis=(1, 2))
        if self.confidence is None:
            self.confidence = ok.astype(np.float64)
        if self.track_id is None:
            self.track_id = np.where(ok, 0, -1)
        if self.forehead is None:
            self.forehead = np.full((t, 7, 2), np.nan)
        if self.corrected is None:
            self.corrected = np.zeros(t, dtype=bool)
        self.confidence = np.asarray(self.confidence, dtype=np.float64)
        self.track_id = np.asarray(self.track_id, dtype=np.int64)
        self.forehead = np.asarray(self.forehead, dtype=np.float64)
        self.corrected = np.asarray(self.corrected, dtype=bool)
        if self.point_confidence is None:
            self.point_confidence = np.repeat(self.confidence[:, None], 68, axis=1)
        self.point_confidence = np.asarray(self.point_confidence, dtype=np.float64)
        for name, arr, shape in (
            ("confidence", self.confidence, (t,)),
            ("track_id", self.track_id, (t,)),
            ("forehead", self.forehead, (t, 7, 2)),
            ("corrected", self.corrected, (t,)),
            ("point_confidence", self.point_confidence, (t, 68)),
        ):
            if arr.shape != shape:
                raise LandmarkError(f"{name} must have shape {shape}, got {arr.shape}")
        self.forehead_anchors = sorted({int(k) for k in self.forehead_anchors})
        if any(not 0 <= k < t for k in self.forehead_anchors):
            raise LandmarkError(f"forehead anchors {self.forehead_anchors} outside 0..{t - 1}")
        self.cuts = sorted({int(k) for k in self.cuts})
        if any(not 0 < k < t for k in self.cuts):
            raise LandmarkError(f"shot cuts {self.cuts} outside 1..{t - 1}")

    # -- editing -------------------------------------------------------------------------
    def refresh_forehead(self, method: str = "similarity", smooth: float = 1.5) -> None:
        """Recompute every frame's forehead points from the anchors; with no anchor yet,
        place them automatically on the first frame with a face and make that the anchor."""
        from tssw.landmarks.forehead import place_forehead, propagate_forehead

        anchors = sorted(k for k in set(self.forehead_anchors) if self.found[k])
        if not anchors:
            first = np.flatnonzero(self.found)
            if len(first) == 0:
                self.forehead[:] = np.nan
                self.forehead_anchors = []
                return
            k = int(first[0])
            self.forehead[k] = place_forehead(self.points[k])
            anchors = [k]
        self.forehead_anchors = anchors
        fh = {k: self.forehead[k] for k in anchors}
        self.forehead = propagate_forehead(self.points, fh, method=method, smooth=smooth)

    def set_forehead(self, frame: int, points7: np.ndarray, **kw) -> None:
        """Place frame ``frame``'s forehead points by hand; later frames follow them."""
        pts = np.asarray(points7, dtype=np.float64)
        if pts.shape != (7, 2) or not np.isfinite(pts).all():
            raise ValueError(f"forehead points must be a finite (7, 2) array, got {pts.shape}")
        if not self.found[frame]:
            raise LandmarkError(f"frame {frame} has no face landmarks to attach forehead points to")
        self.forehead[frame] = pts
        self.forehead_anchors = sorted(set(self.forehead_anchors) | {int(frame)})
        self.refresh_forehead(**kw)

    def set_points(self, frame: int, points68: np.ndarray) -> None:
        """Replace frame ``frame``'s 68 points by hand-corrected ones (marked ``corrected``)."""
        pts = np.asarray(points68, dtype=np.float64)
        if pts.shape != (68, 2):
            raise ValueError(f"points must be (68, 2), got {pts.shape}")
        self.points[frame] = pts
        self.corrected[frame] = True
        self.confidence[frame] = 1.0 if np.isfinite(pts).all() else 0.0
        self.point_confidence[frame] = self.confidence[frame]
        if self.track_id[frame] < 0 and np.isfinite(pts).all():
            self.track_id[frame] = int(self.meta.get("track", 0))
        if self.forehead_anchors:
            self.refresh_forehead()

    def __len__(self) -> int:
        return self.points.shape[0]

    @property
    def found(self) -> np.ndarray:
        """(T,) bool: frames with a complete face."""
        return np.isfinite(self.points).all(axis=(1, 2))

    def validate_for(self, video_info, path: str | None = None) -> None:
        """Raise :class:`LandmarkError` unless this sequence belongs to the given video.

        Parameters
        ----------
        video_info : VideoInfo-like (width, height, frame_count; fps and path optional)
        path : str, optional
            The video file; when given (or ``video_info.path`` is a file) and this sequence
            has a content hash, the file's hash must match too.
        """
        v = self.video
        why = []
        if int(video_info.frame_count) != v.frame_count or len(self) != v.frame_count:
            why.append(
                f"it has {len(self)} frames of landmarks for a {v.frame_count}-frame video, "
                f"but this video has {int(video_info.frame_count)} frames"
            )
        if (int(video_info.width), int(video_info.height)) != (v.width, v.height):
            why.append(
                f"it was made for {v.width}x{v.height} frames, "
                f"this video is {int(video_info.width)}x{int(video_info.height)}"
            )
        path = path or getattr(video_info, "path", None)
        if (
            v.content_hash
            and path
            and os.path.isfile(path)
            and not same_content(path, str(v.content_hash))
        ):
            why.append(f"the file content differs from the video it was made for ({v.name!r})")
        if why:
            target = os.path.basename(path) if path else "this video"
            raise LandmarkError(f"landmarks do not match {target}: " + "; ".join(why))

    @classmethod
    def from_results(cls, video: VideoIdentity, results, meta: dict | None = None):
        """Collect tracker results (objects with index, points, confidence, track_id, and
        optionally point_confidence and cut) into a sequence; frames the results do not
        cover stay missing."""
        t = video.frame_count
        pts = np.full((t, 68, 2), np.nan)
        confidence = np.zeros(t)
        point_conf = np.zeros((t, 68))
        track = np.full(t, -1)
        cuts = []
        seen = 0
        for r in results:
            if not 0 <= r.index < t:
                raise LandmarkError(
                    f"frame {r.index} is beyond the video's {t} frames: the frame count is wrong"
                )
            pts[r.index], confidence[r.index], track[r.index] = r.points, r.confidence, r.track_id
            pc = getattr(r, "point_confidence", None)
            point_conf[r.index] = r.confidence if pc is None else pc
            if getattr(r, "cut", False) and r.index > 0:
                cuts.append(int(r.index))
            seen += 1
        if seen != t:
            raise LandmarkError(f"tracked {seen} frames but the video has {t}")
        return cls(
            video,
            pts,
            confidence,
            track,
            meta=dict(meta or {}),
            point_confidence=point_conf,
            cuts=cuts,
        )
