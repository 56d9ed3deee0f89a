"""Save and reopen a project as versioned JSON (clip, landmarks, hand edits, mode, params).

The file is self-contained: detected landmarks are stored too, so reopening does not rerun
the analysis. NaN (missing) coordinates are written as ``null``. Writing goes to a
temporary name, flushed to disk (fsync) and renamed at the end, so a crash never leaves half
a project file; the file gets the user's normal mode (umask), not the temp file's 0600.
Reading validates the whole document first (:mod:`app.project.schema`).
"""

from __future__ import annotations

import json
import math
import os
import tempfile

import numpy as np

from app.project.model import MODE_DEFAULTS, MODES, Project
from app.project.schema import FORMAT, VERSION, ProjectFileError, load

__all__ = ["FORMAT", "VERSION", "ProjectFileError", "apply", "read", "save", "to_dict"]


def _points_to_json(a: np.ndarray) -> list:
    # Python floats (tolist), not numpy scalars: the same values, ~5x faster (the autosave
    # of a 300-frame clip ran ~100 ms on the GUI thread)
    rows = np.asarray(a, dtype=np.float64).tolist()
    return [[round(v, 3) if math.isfinite(v) else None for v in row] for row in rows]


def _points_from_json(rows: list, k: int) -> np.ndarray:
    a = np.array([[np.nan if v is None else v for v in row] for row in rows], float)
    if a.shape != (k, 2):
        raise ProjectFileError(f"expected {k} points per frame, found shape {a.shape}")
    return a


def to_dict(project: Project, autosave: bool = False, folder: str | None = None) -> dict:
    """The JSON-ready content of ``project``; an ``autosave`` also keeps where the project
    was saved, so a recovered session saves back there. With ``folder`` (the project
    file's), the clip's path relative to it is stored too, so a moved folder still opens."""
    info = project.info
    if info is None:
        raise ProjectFileError("there is no clip open to save")
    t_done = np.flatnonzero(project.analysed)
    return {
        "format": FORMAT,
        "version": VERSION,
        "clip": {
            "path": os.path.abspath(info.path),
            "width": info.width,
            "height": info.height,
            "fps": [info.fps.numerator, info.fps.denominator],
            "frame_count": info.frame_count,
            "relative_path": None if folder is None else _relative(info.path, folder),
        },
        "current_frame": project.current_frame,
        "in_point": project.in_point,
        "out_point": project.out_point,
        "mode": project.mode,
        "mode_params": project.mode_params,
        "alpha": project.alpha,
        "beta": project.beta,
        "method": project.method,
        "face_track": project.face_track,
        "project_path": project.path if autosave else None,
        "landmarks": {
            str(int(t)): {
                "points": _points_to_json(project.detected[t]),
                "confidence": None
                if not np.isfinite(project.confidence[t])
                else float(project.confidence[t]),
                **_point_confidence_json(project, t),
            }
            for t in t_done
        },
        "cuts": sorted(int(k) for k in project.cuts),
        "landmark_edits": {str(t): _points_to_json(p) for t, p in project.landmark_edits.items()},
        "forehead_edits": {str(t): _points_to_json(p) for t, p in project.forehead_edits.items()},
        "keyframes": [
            {"mode": m, "param": k, "keys": [[t, v, r] for t, (v, r) in sorted(keyed.items())]}
            for (m, k), keyed in project.keyframes.items()
        ],
    }


def _point_confidence_json(project, t: int) -> dict:
    """Frame ``t``'s per-point confidence where it differs from the frame's (a covered
    part): most frames store none."""
    pc, c = project.point_confidence[t], project.confidence[t]
    if not np.isfinite(pc).all() or (np.isfinite(c) and np.all(np.abs(pc - c) < 5e-4)):
        return {}
    return {"point_confidence": [float(v) for v in np.clip(pc, 0.0, 1.0)]}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path``: temp file in the same folder, fsync, rename, mode 0666
    less the umask."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tssw-project-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    try:  # the rename itself survives a power cut once the folder is flushed
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


def _relative(path: str, folder: str) -> str | None:
    try:
        return os.path.relpath(os.path.abspath(path), os.path.abspath(folder))
    except ValueError:  # another drive (Windows)
        return None


def save(project: Project, path: str, autosave: bool = False) -> None:
    """Write ``project`` to ``path`` atomically."""
    folder = None if autosave else os.path.dirname(os.path.abspath(path))
    write_document(path, to_dict(project, autosave, folder))


def write_document(path: str, doc: dict) -> None:
    """Write a :func:`to_dict` document to ``path`` atomically (any thread)."""
    write_atomic(path, dumps(doc))


def dumps(doc: dict) -> str:
    """Compact JSON of a project document, the landmarks frame by frame: one
    ``json.dumps`` of a long clip's landmarks holds the GIL for tens of milliseconds (the
    GUI thread waits that long behind a background autosave); many small ones let it in."""
    sep = (",", ":")
    frames = doc.get("landmarks")
    rest = {k: v for k, v in doc.items() if k != "landmarks"}
    if not frames or not rest:
        return json.dumps(doc, separators=sep)
    body = ",".join(f"{json.dumps(k)}:{json.dumps(v, separators=sep)}" for k, v in frames.items())
    return json.dumps(rest, separators=sep)[:-1] + ',"landmarks":{' + body + "}}"


def locate_clip(data: dict, project_path: str | None) -> str | None:
    """The clip of a read project: its stored path, else its path relative to the project
    file (the folder was moved), else None (the caller offers to relink it)."""
    clip = data["clip"]
    if os.path.exists(clip["path"]):
        return clip["path"]
    rel = clip.get("relative_path")
    if rel and project_path:
        candidate = os.path.join(os.path.dirname(os.path.abspath(project_path)), rel)
        if os.path.exists(candidate):
            return os.path.normpath(candidate)
    return None


def read(path: str) -> dict:
    """Read and validate a project file as a whole (see :func:`app.project.schema.load`);
    raises :class:`ProjectFileError` with the reason. Nothing is applied."""
    return load(path)


def apply(project: Project, data: dict, modified: bool = False) -> None:
    """Restore landmarks, edits and settings from ``data`` (a document from :func:`read`)
    onto a project whose clip is open; ``modified`` marks the result as unsaved (a
    recovered autosave is).

    The caller opens ``data["clip"]["path"]`` first (that needs the engine's reader); this
    checks the clip matches what the project was made for, and builds everything before
    changing the project, so a mismatch leaves it as it was.
    """
    info = project.info
    clip = data["clip"]
    if info is None or info.frame_count != clip["frame_count"]:
        raise ProjectFileError(
            f"the clip has {project.frame_count} frames but the project was made for "
            f"{clip['frame_count']}: it belongs to another video"
        )
    if (info.width, info.height) != (clip["width"], clip["height"]):
        raise ProjectFileError(
            f"the clip is {info.width}x{info.height} but the project was made for "
            f"{clip['width']}x{clip['height']}: it belongs to another video"
        )
    n = project.frame_count
    detected, confidence = project.detected.copy(), project.confidence.copy()
    point_confidence = project.point_confidence.copy()
    analysed = project.analysed.copy()
    for key, entry in data["landmarks"].items():
        t = int(key)
        detected[t] = _points_from_json(entry["points"], 68)
        confidence[t] = np.nan if entry["confidence"] is None else entry["confidence"]
        pc = entry.get("point_confidence")
        point_confidence[t] = confidence[t] if pc is None else pc
        analysed[t] = True
    landmark_edits = {int(t): _points_from_json(p, 68) for t, p in data["landmark_edits"].items()}
    forehead_edits = {int(t): _points_from_json(p, 7) for t, p in data["forehead_edits"].items()}
    params = {m: dict(MODE_DEFAULTS[m]) for m in MODES}
    for mode, values in data["mode_params"].items():
        params[mode].update(values)
    # Everything is built: apply it at once.
    project.detected, project.confidence, project.analysed = detected, confidence, analysed
    project.point_confidence, project.cuts = point_confidence, set(data["cuts"])
    project.landmark_edits, project.forehead_edits = landmark_edits, forehead_edits
    project.mode_params = params
    project.keyframes = {  # validated by the schema (frames inside the clip, ramps known)
        (e["mode"], e["param"]): {int(t): (float(v), str(r)) for t, v, r in e["keys"]}
        for e in data["keyframes"]
    }
    project.mode = data["mode"]
    project.alpha, project.beta = float(data["alpha"]), float(data["beta"])
    project.method = data["method"]
    project.face_track = data["face_track"]
    project.in_point = int(data["in_point"])
    project.out_point = int(data["out_point"])
    project.version += 1
    project.dirty = modified
    project.landmarks_changed.emit(0, n)
    project.mode_changed.emit(project.mode)
    project.params_changed.emit()
    project.range_changed.emit()
    project.keyframes_changed.emit()
    project.set_frame(int(data["current_frame"]))
