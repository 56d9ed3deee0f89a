"""Landmark files: versioned JSON sequences, CSV export/import, 300-W ``.pts`` files.

JSON (``"format": "tssw-landmarks", "version": 1``)::

    {"format": "tssw-landmarks", "version": 1, "layout": "ibug68",
     "video": {"name", "width", "height", "frame_count", "fps": "30000/1001", "content_hash"},
     "meta": {...}, "forehead_anchors": [frames whose forehead points were placed],
     "frames": [{"points": [[x, y] x 68] or null, "confidence": c, "track": id,
                 "forehead": [[x, y] x 7] or null, "corrected": false,
                 "point_confidence": [c x 68] (only where some point differs from
                 "confidence")}, ...],
     "cuts": [frames where a new shot starts] (optional)}

A file without ``point_confidence`` (older files) gets each frame's ``confidence`` for
every point; one without ``cuts`` has none.

Coordinates are 0-based ``(x, y)`` pixels; a missing point is ``null``. ``.pts`` files use
300-W's convention of 1-based pixels, converted on read and write. All writers go through a
temporary file renamed at the end, so a failed write never leaves a half file behind.
"""

from __future__ import annotations

import csv
import json
import math
import os

import numpy as np

from tssw.errors import LandmarkError
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity

FORMAT = "tssw-landmarks"
VERSION = 1


def _atomic_write(path: str, write) -> None:
    """Call ``write(file)`` on a temporary file next to ``path``, then rename it over.

    The caller checked ``path`` (:func:`tssw.outputs.check_output`); a write failure
    (disk full...) is an OutputError with one line and leaves nothing behind.
    """
    from tssw.outputs import atomic_output

    with atomic_output(path, "landmarks", checked=True) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            write(fh)


def _pts_to_json(pts: np.ndarray):
    if not np.isfinite(pts).any():
        return None
    return [[None if not math.isfinite(v) else round(float(v), 3) for v in p] for p in pts]


def _pts_from_json(value, k: int, what: str) -> np.ndarray:
    if value is None:
        return np.full((k, 2), np.nan)
    arr = np.array([[np.nan if v is None else v for v in p] for p in value], dtype=np.float64)
    if arr.shape != (k, 2):
        raise LandmarkError(f"{what}: expected {k} points of (x, y), got shape {arr.shape}")
    return arr


def save_json(seq: LandmarkSequence, path: str) -> None:
    """Write a sequence as versioned JSON (atomically)."""
    frames = [
        {
            "points": _pts_to_json(seq.points[t]),
            "confidence": round(float(seq.confidence[t]), 4),
            "track": int(seq.track_id[t]),
            "forehead": _pts_to_json(seq.forehead[t]),
            "corrected": bool(seq.corrected[t]),
            **_point_confidence_json(seq, t),
        }
        for t in range(len(seq))
    ]
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "layout": "ibug68",
        "video": seq.video.to_dict(),
        "meta": seq.meta,
        "forehead_anchors": [int(k) for k in seq.forehead_anchors],
        "cuts": [int(k) for k in seq.cuts],
        "frames": frames,
    }
    _atomic_write(path, lambda fh: json.dump(doc, fh, separators=(",", ":")))


def round_trip(seq: LandmarkSequence, video_info=None, video_path: str | None = None):
    """``seq`` as a saved file gives it back: points at the file's precision (1/1000 px).

    A render that tracks gets these, so it equals every later render from the cache or a
    saved file: on the split bench a 0.0005 px difference had moved a discrete choice
    (neutral frame, guard) and the first render differed by up to 21 grey levels.
    """
    import tempfile

    with tempfile.TemporaryDirectory(prefix="tssw-lm-") as tmp:
        path = os.path.join(tmp, "track.json")
        save_json(seq, path)
        return load_json(path, video_info, video_path)


def _point_confidence_json(seq: LandmarkSequence, t: int) -> dict:
    """Frame ``t``'s per-point confidence, written only where it differs from the frame's
    confidence (most frames: the file stays small)."""
    pc = seq.point_confidence[t]
    if np.all(np.abs(pc - seq.confidence[t]) < 5e-4):
        return {}
    return {"point_confidence": [round(float(c), 3) for c in pc]}


def _point_confidence(frames: list):
    """(T, 68) per-point confidence from the frames, None when the file has none (older
    files); a frame without it uses its confidence for every point."""
    if not any("point_confidence" in f for f in frames):
        return None
    return np.array(
        [
            f["point_confidence"]
            if f.get("point_confidence") is not None
            else [float(f.get("confidence", 0.0))] * 68
            for f in frames
        ],
        dtype=np.float64,
    ).reshape(len(frames), 68)


def load_json(path: str, video_info=None, video_path: str | None = None) -> LandmarkSequence:
    """Read a JSON sequence; with ``video_info``, also check it belongs to that video.

    Raises
    ------
    LandmarkError
        The file is not a tssw landmarks file, is of a newer version, is malformed (see
        :mod:`tssw.landmarks.schema`), or does not match the video (the message says which
        of frame count, size, content).
    """
    from tssw.landmarks.schema import read_document

    # The whole document is checked before anything is built (one LandmarkError, one line).
    expected = None if video_info is None else int(video_info.frame_count)
    doc = read_document(path, VERSION, expected)
    try:
        frames = doc["frames"]
        video = VideoIdentity.from_dict(doc["video"])
        seq = LandmarkSequence(
            video=video,
            points=np.stack(
                [_pts_from_json(f["points"], 68, f"frame {i}") for i, f in enumerate(frames)]
            )
            if frames
            else np.zeros((0, 68, 2)),
            confidence=[float(f.get("confidence", 0.0)) for f in frames],
            track_id=[int(f.get("track", -1)) for f in frames],
            forehead=np.stack(
                [
                    _pts_from_json(f.get("forehead"), 7, f"frame {i} forehead")
                    for i, f in enumerate(frames)
                ]
            )
            if frames
            else np.zeros((0, 7, 2)),
            corrected=[bool(f.get("corrected", False)) for f in frames],
            meta=dict(doc.get("meta") or {}),
            forehead_anchors=[int(k) for k in doc.get("forehead_anchors", [])],
            point_confidence=_point_confidence(frames),
            cuts=[int(k) for k in doc.get("cuts", [])],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise LandmarkError(f"{path} is a malformed landmarks file ({exc!r})") from None
    if len(seq) != video.frame_count:
        raise LandmarkError(
            f"{path} is inconsistent: {len(seq)} frames for a {video.frame_count}-frame video"
        )
    if video_info is not None:
        seq.validate_for(video_info, video_path)
    return seq


# -- CSV ---------------------------------------------------------------------------------
def _csv_header() -> list[str]:
    cols = ["frame", "confidence", "track", "corrected"]
    cols += [f"{a}{i}" for i in range(68) for a in ("x", "y")]
    cols += [f"f{a}{i}" for i in range(7) for a in ("x", "y")]
    return cols


def _cell(v: float) -> str:
    return "" if not math.isfinite(v) else f"{v:.3f}"


def save_csv(seq: LandmarkSequence, path: str) -> None:
    """One row per frame: frame, confidence, track, corrected, x0, y0 .. x67, y67, fx0 ..
    fy6 (forehead). Missing values are empty cells. Written atomically."""

    def write(fh):
        w = csv.writer(fh)
        w.writerow(_csv_header())
        for t in range(len(seq)):
            row = [t, f"{seq.confidence[t]:.4f}", int(seq.track_id[t]), int(seq.corrected[t])]
            row += [_cell(v) for v in seq.points[t].ravel()]
            row += [_cell(v) for v in seq.forehead[t].ravel()]
            w.writerow(row)

    _atomic_write(path, write)


def load_csv(path: str, video: VideoIdentity) -> LandmarkSequence:
    """Read a CSV written by :func:`save_csv` (or by hand with the same columns).

    CSV carries no video identity, so the caller gives it; the row count must equal
    ``video.frame_count`` and rows must be frames 0..T-1 in order.
    """
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise LandmarkError(f"CSV file not found: {path}") from None
    except UnicodeDecodeError:
        raise LandmarkError(f"{path} is not a text CSV file") from None
    header = _csv_header()
    if not rows or rows[0][: len(header)] != header[: len(rows[0])] or len(rows[0]) < 140:
        raise LandmarkError(f"{path} does not have the landmark CSV columns (frame, ..., y67)")
    body = rows[1:]
    n = len(body)
    pts = np.full((n, 68, 2), np.nan)
    fh_pts = np.full((n, 7, 2), np.nan)
    confidence, track, corrected = np.zeros(n), np.full(n, -1), np.zeros(n, dtype=bool)

    def num(s: str) -> float:
        return float(s) if s.strip() else np.nan

    try:
        for t, row in enumerate(body):
            if int(row[0]) != t:
                raise LandmarkError(f"{path}: row {t + 2} is frame {row[0]}, expected {t}")
            confidence[t], track[t], corrected[t] = num(row[1]), int(row[2]), row[3] == "1"
            pts[t] = np.array([num(v) for v in row[4:140]]).reshape(68, 2)
            if len(row) >= 154:
                fh_pts[t] = np.array([num(v) for v in row[140:154]]).reshape(7, 2)
    except (ValueError, IndexError) as exc:
        raise LandmarkError(f"{path}: malformed row {t + 2} ({exc})") from None
    if n != video.frame_count:
        raise LandmarkError(f"{path} has {n} frames, the video has {video.frame_count}")
    confidence = np.where(np.isfinite(confidence), confidence, 0.0)
    return LandmarkSequence(video, pts, confidence, track, fh_pts, corrected)


# -- .pts (300-W) ------------------------------------------------------------------------
def read_pts(path: str) -> np.ndarray:
    """Read a 300-W ``.pts`` file: returns (K, 2) 0-based (x, y) (the file is 1-based)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise LandmarkError(f".pts file not found: {path}") from None
    except UnicodeDecodeError:
        raise LandmarkError(f"{path} is not a text .pts file") from None
    try:
        head, rest = text.split("{", 1)
        body = rest.split("}", 1)[0]
        n = int(
            next(ln for ln in head.splitlines() if ln.strip().startswith("n_points")).split(":")[1]
        )
        pts = np.array([[float(v) for v in ln.split()] for ln in body.splitlines() if ln.strip()])
    except (ValueError, StopIteration, IndexError) as exc:
        raise LandmarkError(f"{path} is not a valid .pts file ({exc!r})") from None
    if pts.shape != (n, 2):
        raise LandmarkError(f"{path}: header says {n} points, found {len(pts)}")
    return pts - 1.0


def write_pts(path: str, points: np.ndarray) -> None:
    """Write (K, 2) 0-based points as a 300-W ``.pts`` file (1-based), atomically."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must be (K, 2), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError(".pts files cannot hold missing points (NaN)")

    def write(fh):
        fh.write(f"version: 1\nn_points: {len(pts)}\n{{\n")
        for x, y in pts + 1.0:
            fh.write(f"{x:.6f} {y:.6f}\n")
        fh.write("}\n")

    _atomic_write(path, write)


def save_pts_folder(seq: LandmarkSequence, folder: str, first_frame: int = 1) -> int:
    """Write one 300-VW style ``.pts`` file per frame with a face: ``000001.pts`` is frame 0
    when ``first_frame`` is 1 (300-VW numbers frames from 1). Returns the files written."""
    os.makedirs(folder, exist_ok=True)
    n = 0
    for t in np.flatnonzero(seq.found):
        write_pts(os.path.join(folder, f"{t + first_frame:06d}.pts"), seq.points[t])
        n += 1
    return n


def load_pts_folder(folder: str, video: VideoIdentity, first_frame: int = 1) -> LandmarkSequence:
    """Read a folder of per-frame 68-point ``.pts`` files (named by frame number, e.g.
    300-VW's ``000001.pts``) into a sequence; frames without a file are missing."""
    if not os.path.isdir(folder):
        raise LandmarkError(f"not a folder of .pts files: {folder}")
    pts = np.full((video.frame_count, 68, 2), np.nan)
    found = 0
    for name in sorted(os.listdir(folder)):
        stem, ext = os.path.splitext(name)
        if ext.lower() != ".pts":
            continue
        digits = "".join(ch for ch in stem if ch.isdigit())
        if not digits:
            raise LandmarkError(f"{name}: a per-frame .pts file needs the frame number in its name")
        t = int(digits) - first_frame
        if not 0 <= t < video.frame_count:
            raise LandmarkError(
                f"{name} is frame {t} but the video has frames 0..{video.frame_count - 1}"
            )
        p = read_pts(os.path.join(folder, name))
        if p.shape != (68, 2):
            raise LandmarkError(f"{name} has {len(p)} points; 68 are needed")
        pts[t] = p
        found += 1
    if found == 0:
        raise LandmarkError(f"no .pts files in {folder}")
    return LandmarkSequence(video, pts, meta={"imported_from": os.path.basename(folder)})
