"""Save and reopen a project as versioned JSON (clip, landmarks, hand edits, mode, params).

The file is self-contained: detected landmarks are stored too, so reopening does not rerun
the analysis. NaN (missing) coordinates are written as ``null``. Writing goes to a
temporary name that is renamed at the end, so a crash never leaves half a project file.
"""

from __future__ import annotations

import json
import os
import tempfile

import numpy as np

from app.project.model import MODE_DEFAULTS, MODES, Project
from tssw.errors import TsswError

FORMAT = "tssw-studio-project"
VERSION = 1


class ProjectFileError(TsswError):
    """A project file cannot be read: the message says why."""


def _points_to_json(a: np.ndarray) -> list:
    return [[None if not np.isfinite(v) else round(float(v), 3) for v in row] for row in a]


def _points_from_json(rows: list, k: int) -> np.ndarray:
    a = np.array([[np.nan if v is None else v for v in row] for row in rows], float)
    if a.shape != (k, 2):
        raise ProjectFileError(f"expected {k} points per frame, found shape {a.shape}")
    return a


def to_dict(project: Project) -> dict:
    """The JSON-ready content of ``project``."""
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
        },
        "current_frame": project.current_frame,
        "in_point": project.in_point,
        "out_point": project.out_point,
        "mode": project.mode,
        "mode_params": project.mode_params,
        "alpha": project.alpha,
        "beta": project.beta,
        "method": project.method,
        "landmarks": {
            str(int(t)): {
                "points": _points_to_json(project.detected[t]),
                "confidence": None
                if not np.isfinite(project.confidence[t])
                else float(project.confidence[t]),
            }
            for t in t_done
        },
        "landmark_edits": {str(t): _points_to_json(p) for t, p in project.landmark_edits.items()},
        "forehead_edits": {str(t): _points_to_json(p) for t, p in project.forehead_edits.items()},
        "keyframes": [
            {"mode": m, "param": k, "keys": [[t, v, r] for t, (v, r) in sorted(keyed.items())]}
            for (m, k), keyed in project.keyframes.items()
        ],
    }


def save(project: Project, path: str) -> None:
    """Write ``project`` to ``path`` atomically and remember the path."""
    text = json.dumps(to_dict(project), indent=1)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tssw-project-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read(path: str) -> dict:
    """Read and validate a project file; raises :class:`ProjectFileError` with the reason."""
    try:
        with open(path) as fh:
            data = json.load(fh)
    except OSError as exc:
        raise ProjectFileError(f"cannot read {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise ProjectFileError(f"{path} is not a project file (not JSON: {exc.msg})") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ProjectFileError(f"{path} is not a TSSW Studio project file")
    if data.get("version", 0) > VERSION:
        raise ProjectFileError(
            f"{path} was written by a newer TSSW Studio (format version {data['version']}, "
            f"this one reads up to {VERSION})"
        )
    if data.get("mode") not in MODES:
        raise ProjectFileError(f"{path}: unknown mode {data.get('mode')!r}")
    return data


def apply(project: Project, data: dict) -> None:
    """Restore landmarks, edits and settings from ``data`` onto a project whose clip is open.

    The caller opens ``data["clip"]["path"]`` first (that needs the engine's reader); this
    checks the clip matches what the project was made for.
    """
    info = project.info
    clip = data["clip"]
    if info is None or info.frame_count != clip["frame_count"]:
        raise ProjectFileError(
            f"the clip has {project.frame_count} frames but the project was made for "
            f"{clip['frame_count']}: it belongs to another video"
        )
    try:
        for key, entry in data.get("landmarks", {}).items():
            t = int(key)
            project.detected[t] = _points_from_json(entry["points"], 68)
            conf = entry.get("confidence")
            project.confidence[t] = np.nan if conf is None else conf
            project.analysed[t] = True
        project.landmark_edits = {
            int(t): _points_from_json(p, 68) for t, p in data.get("landmark_edits", {}).items()
        }
        project.forehead_edits = {
            int(t): _points_from_json(p, 7) for t, p in data.get("forehead_edits", {}).items()
        }
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ProjectFileError(f"the project's landmarks are malformed: {exc}") from exc
    params = {m: dict(MODE_DEFAULTS[m]) for m in MODES}
    for mode, values in data.get("mode_params", {}).items():
        if mode in params:
            params[mode].update(values)
    project.mode_params = params
    try:
        project.keyframes = {
            (str(e["mode"]), str(e["param"])): {int(t): (float(v), str(r)) for t, v, r in e["keys"]}
            for e in data.get("keyframes", [])
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise ProjectFileError(f"the project's keyframes are malformed: {exc}") from exc
    project.mode = data["mode"]
    project.alpha = float(data.get("alpha", 0.8))
    project.beta = float(data.get("beta", 1.0))
    project.method = data.get("method", "tssw")
    n = project.frame_count
    project.in_point = int(np.clip(data.get("in_point", 0), 0, n - 1))
    project.out_point = int(np.clip(data.get("out_point", n - 1), project.in_point, n - 1))
    project.dirty = False
    project.landmarks_changed.emit(0, n)
    project.mode_changed.emit(project.mode)
    project.params_changed.emit()
    project.range_changed.emit()
    project.keyframes_changed.emit()
    project.set_frame(int(data.get("current_frame", 0)))
