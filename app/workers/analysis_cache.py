"""The editor's landmark analysis kept per clip, so a clip opened again is not re-tracked.

A finished :func:`app.workers.analysis.landmark_analysis` leaves everything it sent the
editor (every frame's followed face with its confidences, every face the tracker saw, the
shot cuts and the timeline's thumbnails) in one ``.npz`` beside the engine's landmark
cache (:mod:`tssw.landmarks.cache`: the same folder, key and tracker version, so ``tssw
cache clear`` empties both). Opening the clip again replays those messages in a fraction
of a second instead of tracking again (a 4,800-frame clip: 101 s, then 0.02 s). An entry is
used only when it loads whole and matches the clip's content, frame count, tracker
version and the analysis' settings (followed track, thumbnail spacing); anything else is
deleted and the clip analysed again. The file is written under a temporary name and
renamed (:mod:`tssw.outputs`).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

#: Frames per replayed "points" message (the GUI applies them in batches).
REPLAY_CHUNK = 200
SUFFIX = ".analysis.npz"


def entry_path(key: str, frames: int, every: int, track: int | None) -> Path:
    from tssw.landmarks.cache import PREFIX_LEN, cache_dir

    t = "auto" if track is None else str(int(track))
    return cache_dir() / f"{key.split(':')[-1][:PREFIX_LEN]}-{frames}-e{every}-t{t}{SUFFIX}"


def clip_key(path: str) -> str | None:
    """The clip's content key (:func:`tssw.landmarks.cache.source_key`), None if unreadable."""
    from tssw.landmarks.cache import source_key

    try:
        return source_key(path)
    except OSError:
        return None


def store(entry: Path, key: str, n: int, thumbs: list, points: list) -> None:
    """Save a whole analysis: ``thumbs`` [(t, image)], ``points`` the "points" messages."""
    if not points:
        return
    try:
        _store(entry, key, n, thumbs, points)
    except (ValueError, TypeError):  # messages of an unexpected shape: simply not kept
        pass


def _store(entry: Path, key: str, n: int, thumbs: list, points: list) -> None:
    from tssw.landmarks.cache import TRACK_VERSION
    from tssw.outputs import commit, discard, temp_path

    pts = np.concatenate([m[2].reshape(-1, 68, 2) for m in points]).astype(np.float64)
    conf = np.concatenate([np.asarray(m[3], np.float64).ravel() for m in points])
    pconf = np.concatenate([m[5].reshape(-1, 68) for m in points]).astype(np.float64)
    cuts = np.array(sorted({int(c) for m in points for c in m[6]}), np.int64)
    face_t, face_id, face_pts = [], [], []
    for m in points:
        for k, faces in enumerate(m[4]):
            for tid, fp in faces.items():
                face_t.append(m[1] + k)
                face_id.append(int(tid))
                face_pts.append(np.asarray(fp, np.float64).reshape(68, 2))
    if len(pts) != n:
        return  # not a whole clip (cancelled): nothing to keep
    shapes = {img.shape for _, img in thumbs}
    if len(shapes) > 1:
        return
    imgs = np.stack([img for _, img in thumbs]) if thumbs else np.zeros((0, 1, 1, 3), np.uint8)
    tmp = None
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = temp_path(str(entry))
        with open(tmp, "wb") as f:
            np.savez(f, version=np.array([TRACK_VERSION]), key=np.array([key]),
                     points=pts, confidence=conf, point_confidence=pconf, cuts=cuts,
                     face_t=np.array(face_t, np.int64), face_id=np.array(face_id, np.int64),
                     face_points=np.array(face_pts, np.float64).reshape(-1, 68, 2),
                     thumb_t=np.array([t for t, _ in thumbs], np.int64),
                     thumbs=imgs.astype(np.uint8))  # fmt: skip
        commit(tmp, str(entry))
    except OSError:  # a read-only or full cache folder only costs the next open its wait
        if tmp is not None:
            discard(tmp)


def _check(d, key: str, n: int) -> dict:
    """The entry's arrays, checked whole (shapes, types, ranges); raises ValueError."""
    from tssw.landmarks.cache import TRACK_VERSION

    need = ("version", "key", "points", "confidence", "point_confidence", "cuts", "face_t",
            "face_id", "face_points", "thumb_t", "thumbs")  # fmt: skip
    if any(k not in d for k in need):
        raise ValueError("an entry without all its arrays")
    a = {k: d[k] for k in need}
    if int(a["version"][0]) != TRACK_VERSION or str(a["key"][0]) != key:
        raise ValueError("an entry of another clip or tracker version")
    shapes = {"points": (n, 68, 2), "confidence": (n,), "point_confidence": (n, 68)}
    for k, shape in shapes.items():
        if a[k].shape != shape or a[k].dtype != np.float64:
            raise ValueError(f"{k}: {a[k].shape} {a[k].dtype}, expected {shape} float64")
    m = len(a["face_t"])
    if a["face_id"].shape != (m,) or a["face_points"].shape != (m, 68, 2):
        raise ValueError("faces of mismatched lengths")
    for k in ("cuts", "face_t", "thumb_t"):
        v = a[k]
        if v.ndim != 1 or v.dtype.kind != "i" or (len(v) and (v.min() < 0 or v.max() >= n)):
            raise ValueError(f"{k}: frame numbers outside the clip")
    th = a["thumbs"]
    if th.dtype != np.uint8 or th.ndim != 4 or th.shape[0] != len(a["thumb_t"]) or th.shape[3] != 3:
        raise ValueError("thumbnails of the wrong shape")
    return a


def load(entry: Path, key: str, n: int) -> dict | None:
    """The entry's arrays when it is whole and of this clip; else None (and it is deleted)."""
    if not entry.is_file():
        return None
    try:
        with open(entry, "rb") as f, np.load(f, allow_pickle=False) as d:
            return _check(d, key, n)
    except Exception:  # noqa: BLE001 - a damaged entry of any kind is analysed again
        with contextlib.suppress(OSError):
            os.unlink(entry)
        return None


def replay(a: dict, n: int):
    """The messages of :func:`app.workers.analysis.landmark_analysis` from an entry."""
    for t, img in zip(a["thumb_t"], a["thumbs"], strict=True):
        yield ("thumb", int(t), np.ascontiguousarray(img))
    faces: list[dict] = [{} for _ in range(n)]
    for t, tid, fp in zip(a["face_t"], a["face_id"], a["face_points"], strict=True):
        faces[int(t)][int(tid)] = fp
    cuts = [int(c) for c in a["cuts"]]
    for s in range(0, n, REPLAY_CHUNK):
        e = min(n, s + REPLAY_CHUNK)
        yield ("points", s, a["points"][s:e], a["confidence"][s:e], faces[s:e],
               a["point_confidence"][s:e], [c for c in cuts if s <= c < e])  # fmt: skip
        yield ("progress", e, n)
