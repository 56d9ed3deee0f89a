"""The project model: one clip, its landmarks and hand edits, the mode and its parameters.

Views never talk to each other; they listen to this model's signals and call its setters.
The model holds numpy arrays and plain values only, so a snapshot of it can be handed to a
worker thread (see :mod:`app.workers.threads`) without sharing Qt objects.

Coordinates are ``(x, y)`` pixels, 0-based, as everywhere in ``tssw``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from PySide6.QtCore import QObject, Signal

from tssw.modes import MODE_NAMES
from tssw.modes.shape import CONTROL_NAMES as SHAPE_CONTROLS
from tssw.pipeline import DEFAULT_METHOD, METHODS
from tssw.warp import DEFAULT_ALPHA, DEFAULT_BETA

N_POINTS = 68
N_FOREHEAD = 7
MODES = MODE_NAMES  # the engine's list, in the picker's order

# Defaults of each mode's own settings; the panels edit these dicts through set_mode_param.
MODE_DEFAULTS: dict[str, dict] = {
    "expression": {"c": 1.3},
    "beauty": {"strength": 0.7, "subset": "F"},
    "shape": {name: 0.0 for name in SHAPE_CONTROLS},
    "makeup": {"template": "", "detail": 0.8, "colour": 0.6, "smooth": 0.7, "skin_only": False},
    "replacement": {"source": "", "offset": 0, "auto_offset": True},
}


@dataclass(frozen=True)
class ClipInfo:
    """What the editor needs to know about the open clip (copied from the engine's reader)."""

    path: str
    width: int
    height: int
    fps: Fraction
    frame_count: int
    has_audio: bool = False


class Project(QObject):
    """The evented model of one editing session.

    Signals
    -------
    clip_changed : a new clip was opened; every view resets.
    frame_changed(int) : the current frame moved.
    landmarks_changed(int, int) : detected landmarks of frames ``[a, b)`` arrived or changed.
    edits_changed(int) : hand edits (landmarks or forehead points) of one frame changed.
    mode_changed(str) : a different mode was picked.
    params_changed : alpha, beta, method or a mode setting changed.
    range_changed : the in or out point moved.
    changed : something worth saving changed (an autosave follows a few seconds later).
    modified_changed(bool) : the unsaved-changes state flipped (the title's ``*``).
    """

    clip_changed = Signal()
    frame_changed = Signal(int)
    landmarks_changed = Signal(int, int)
    edits_changed = Signal(int)
    mode_changed = Signal(str)
    params_changed = Signal()
    range_changed = Signal()
    changed = Signal()
    modified_changed = Signal(bool)
    face_track_changed = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.info: ClipInfo | None = None
        # Bumped on every change of landmarks or edits: workers cache per version.
        self.version = 0
        self._reset_clip_state(0)
        self.mode = "expression"
        self.mode_params = copy.deepcopy(MODE_DEFAULTS)
        # The engine's defaults: the paper's alpha, beta 5 (see tssw.warp.DEFAULT_BETA).
        self.alpha = DEFAULT_ALPHA
        self.beta = DEFAULT_BETA
        self.method = DEFAULT_METHOD
        self.path: str | None = None  # where the project was last saved
        self.face_track: int | None = None  # the tracked face the user picked (None: auto)
        self._dirty = False

    # ---- unsaved changes ---------------------------------------------------------------
    @property
    def dirty(self) -> bool:
        """True when there are changes not saved to ``path``."""
        return self._dirty

    @dirty.setter
    def dirty(self, value: bool) -> None:
        value = bool(value)
        if value != self._dirty:
            self._dirty = value
            self.modified_changed.emit(value)

    def _touch(self) -> None:
        self.dirty = True
        self.changed.emit()

    # ---- clip and landmarks ------------------------------------------------------------
    def _reset_clip_state(self, n: int) -> None:
        self.current_frame = 0
        self.in_point = 0
        self.out_point = max(n - 1, 0)
        # Detected landmarks (T, 68, 2), NaN where not analysed yet or no face.
        self.detected = np.full((n, N_POINTS, 2), np.nan)
        self.confidence = np.full(n, np.nan)
        # Per-point fit confidence (T, 68), low on a covered part (NaN: the frame's own), and
        # the frames where the tracker saw a shot cut: what the track smoother needs.
        self.point_confidence = np.full((n, N_POINTS), np.nan)
        self.cuts: set[int] = set()
        self.analysed = np.zeros(n, bool)
        # Hand edits: frame -> (68, 2) corrected landmarks / (7, 2) forehead points.
        self.landmark_edits: dict[int, np.ndarray] = {}
        self.forehead_edits: dict[int, np.ndarray] = {}
        # Every tracked face per frame, {track id: (68, 2) points} (the viewer outlines them).
        self.faces: list[dict] = [{} for _ in range(n)]
        # Per-frame forehead points propagated by the engine (T, 7, 2), NaN where unknown.
        self.forehead = np.full((n, N_FOREHEAD, 2), np.nan)
        # Keyframed mode parameters: (mode, param) -> {frame: (value, ramp)}.
        self.keyframes: dict[tuple[str, str], dict[int, tuple[float, str]]] = {}

    def set_clip(self, info: ClipInfo) -> None:
        """Adopt a newly opened clip; all landmarks and edits are cleared."""
        self.info = info
        self._reset_clip_state(info.frame_count)
        self.face_track = None
        self.path = None
        self.dirty = False  # opening a clip alone is nothing to save
        self.clip_changed.emit()
        self.frame_changed.emit(0)

    @property
    def frame_count(self) -> int:
        return 0 if self.info is None else self.info.frame_count

    def set_detected(
        self, start: int, points: np.ndarray, confidence: np.ndarray, edited: bool = False,
        point_confidence: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        """Store analysis results for frames ``start .. start+len(points)``.

        Parameters
        ----------
        points : (k, 68, 2) float, NaN rows where no face was found.
        confidence : (k,) float in [0, 1].
        edited : the user caused them (a re-track after a drag, its undo): unsaved work.
        point_confidence : (k, 68) float in [0, 1] or None (then each frame's confidence).
        """
        stop = start + len(points)
        self.detected[start:stop] = points
        self.confidence[start:stop] = confidence
        self.point_confidence[start:stop] = (
            np.asarray(confidence, float)[:, None] if point_confidence is None
            else point_confidence
        )  # fmt: skip
        self.analysed[start:stop] = True
        self.version += 1
        if edited:
            self._touch()
        self.landmarks_changed.emit(start, stop)

    def landmarks(self, t: int) -> np.ndarray:
        """The landmarks used for frame ``t``: the hand edit if any, else the detection."""
        edit = self.landmark_edits.get(t)
        return edit if edit is not None else self.detected[t]

    def all_landmarks(self) -> np.ndarray:
        """(T, 68, 2) landmarks with hand edits applied."""
        out = self.detected.copy()
        for t, pts in self.landmark_edits.items():
            out[t] = pts
        return out

    def set_landmark_edit(self, t: int, points: np.ndarray | None) -> None:
        """Replace frame ``t``'s landmarks by ``points`` (68, 2); None reverts to detection."""
        self._set_edit(self.landmark_edits, t, points)

    def set_forehead_edit(self, t: int, points: np.ndarray | None) -> None:
        """Hand-place the 7 forehead points (7, 2) on frame ``t``; None removes them."""
        self._set_edit(self.forehead_edits, t, points)

    def _set_edit(self, edits: dict, t: int, points: np.ndarray | None) -> None:
        if points is None:
            edits.pop(t, None)
        else:
            edits[t] = np.array(points, float)
        self.version += 1
        self._touch()
        self.edits_changed.emit(t)

    def forehead_points(self, t: int) -> np.ndarray:
        """(7, 2) forehead points of frame ``t``: hand placement, else the propagated ones."""
        edit = self.forehead_edits.get(t)
        return edit if edit is not None else self.forehead[t]

    def set_face_track(self, track_id: int | None) -> None:
        """Follow face ``track_id`` (a tracker id; None: the tracker's choice). The session
        re-runs the landmark analysis for it; the choice is saved with the project."""
        if track_id != self.face_track:
            self.face_track = track_id
            self._touch()
            self.face_track_changed.emit()

    # ---- time --------------------------------------------------------------------------
    def set_frame(self, t: int) -> None:
        if self.frame_count == 0:
            return
        t = int(np.clip(t, 0, self.frame_count - 1))
        if t != self.current_frame:
            self.current_frame = t
            self.frame_changed.emit(t)

    def set_in_point(self, t: int) -> None:
        self.in_point = int(np.clip(t, 0, self.out_point))
        self._touch()
        self.range_changed.emit()

    def set_out_point(self, t: int) -> None:
        self.out_point = int(np.clip(t, self.in_point, max(self.frame_count - 1, 0)))
        self._touch()
        self.range_changed.emit()

    # ---- mode and parameters -----------------------------------------------------------
    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        if mode != self.mode:
            self.mode = mode
            self._touch()
            self.mode_changed.emit(mode)
            self.params_changed.emit()

    def set_mode_param(self, name: str, value, mode: str | None = None) -> None:
        params = self.mode_params[mode or self.mode]
        if params.get(name) != value:
            params[name] = value
            self._touch()
            self.params_changed.emit()

    def set_params(self, **kw) -> None:
        """Set any of ``alpha``, ``beta``, ``method``; emits once if something changed."""
        changed = False
        for key, value in kw.items():
            if key not in ("alpha", "beta", "method"):
                raise ValueError(f"unknown parameter {key!r}")
            if key == "method" and value not in METHODS:
                raise ValueError(f"unknown method {value!r}")
            if getattr(self, key) != value:
                setattr(self, key, value)
                changed = True
        if changed:
            self._touch()
            self.params_changed.emit()

    # ---- keyframes (tssw.keyframes) -----------------------------------------------------
    keyframes_changed = Signal()

    def keys(self, mode: str, param: str) -> list[tuple[int, float, str]]:
        """Sorted ``(frame, value, ramp)`` keys of ``mode``'s ``param`` (empty: not keyed)."""
        keyed = self.keyframes.get((mode, param), {})
        return [(t, v, r) for t, (v, r) in sorted(keyed.items())]

    def set_keyframe(self, mode: str, param: str, t: int, value: float,
                     ramp: str = "linear") -> None:  # fmt: skip
        """Add (or change) the key of ``mode``'s ``param`` at frame ``t``."""
        from tssw.keyframes import RAMPS, edit_weight

        if ramp not in RAMPS:
            raise ValueError(f"ramp must be one of {', '.join(RAMPS)}")
        keyed = dict(self.keyframes.get((mode, param), {}))
        keyed[int(t)] = (float(value), ramp)
        edit_weight(mode, param, [(k, v, r) for k, (v, r) in keyed.items()], 1)  # validates
        self.keyframes[(mode, param)] = keyed
        self._keys_changed()

    def validate_keys(self, mode: str, param: str, keyed: dict) -> None:
        """ValueError unless ``{frame: (value, ramp)}`` are valid keys of ``mode``'s ``param``."""
        from tssw.keyframes import RAMPS, edit_weight

        for _value, ramp in keyed.values():
            if ramp not in RAMPS:
                raise ValueError(f"ramp must be one of {', '.join(RAMPS)}")
        if keyed:
            edit_weight(mode, param, [(k, v, r) for k, (v, r) in keyed.items()], 1)

    def replace_keys(self, mode: str, param: str, keyed: dict) -> None:
        """Set all keys of ``mode``'s ``param`` at once, ``{frame: (value, ramp)}`` (empty:
        not keyed); the undo steps of :mod:`app.project.undo_params` use it."""
        keyed = {int(t): (float(v), str(r)) for t, (v, r) in keyed.items()}
        self.validate_keys(mode, param, keyed)
        if keyed == self.keyframes.get((mode, param), {}):
            return
        if keyed:
            self.keyframes[(mode, param)] = keyed
        else:
            self.keyframes.pop((mode, param), None)
        self._keys_changed()

    def remove_keyframe(self, mode: str, param: str, t: int) -> bool:
        keyed = self.keyframes.get((mode, param), {})
        if int(t) not in keyed:
            return False
        del keyed[int(t)]
        if not keyed:
            del self.keyframes[(mode, param)]
        self._keys_changed()
        return True

    def _keys_changed(self) -> None:
        self._touch()
        self.keyframes_changed.emit()
        self.params_changed.emit()

    # ---- marks -------------------------------------------------------------------------
    def no_face_frames(self) -> np.ndarray:
        """Indices of analysed frames where no face was found."""
        missing = np.isnan(self.all_landmarks()[:, :, 0]).all(axis=1)
        return np.flatnonzero(self.analysed & missing)

    def low_confidence_frames(self, threshold: float = 0.5) -> np.ndarray:
        conf = np.nan_to_num(self.confidence, nan=1.0)
        return np.flatnonzero(self.analysed & (conf < threshold) & (conf > 0))

    def corrected_frames(self) -> np.ndarray:
        return np.array(sorted(set(self.landmark_edits) | set(self.forehead_edits)), int)

    def landmark_speed(self) -> np.ndarray:
        """(T,) mean landmark motion from the previous frame, px/frame (NaN where unknown)."""
        pts = self.all_landmarks()
        speed = np.full(len(pts), np.nan)
        if len(pts) > 1:
            step = np.linalg.norm(np.diff(pts, axis=0), axis=2)  # (T-1, 68)
            ok = np.isfinite(step)
            n = ok.sum(axis=1)
            # Sum over valid points only: nanmean warns on all-NaN rows (warnings are errors).
            total = np.where(ok, step, 0.0).sum(axis=1)
            speed[1:] = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        return speed
