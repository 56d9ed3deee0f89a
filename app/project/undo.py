"""Undoable edits: one QUndoCommand per user action (a whole drag is one step).

Commands store the frame's state before and after, so undo and redo are exact whatever
happened in between (analysis results arriving, other frames being edited).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtGui import QUndoCommand, QUndoStack

from app.project.model import Project


def _copy(a: np.ndarray | None) -> np.ndarray | None:
    return None if a is None else np.array(a, float)


class SetFrameEdit(QUndoCommand):
    """Set (or clear, with None) the landmark and/or forehead hand edit of one frame.

    Parameters
    ----------
    kind : "landmarks" (68, 2) or "forehead" (7, 2).
    before, after : the frame's hand edit before and after; None means "no hand edit".
    """

    def __init__(self, project: Project, t: int, kind: str, before, after, text: str) -> None:
        super().__init__(text)
        if kind not in ("landmarks", "forehead"):
            raise ValueError(f"unknown edit kind {kind!r}")
        self.project, self.t, self.kind = project, t, kind
        self.before, self.after = _copy(before), _copy(after)

    def _set(self, value) -> None:
        if self.kind == "landmarks":
            self.project.set_landmark_edit(self.t, value)
        else:
            self.project.set_forehead_edit(self.t, value)
        self.project.set_frame(self.t)

    def redo(self) -> None:
        self._set(self.after)

    def undo(self) -> None:
        self._set(self.before)


class Retracked:
    """Detected landmarks of frames ``start .. start+m`` before and after a re-track:
    points (m, 68, 2) and confidences (m,)."""

    def __init__(self, project: Project, start: int, points, confidence) -> None:
        stop = start + len(points)
        self.project, self.start = project, start
        self.before = (project.detected[start:stop].copy(), project.confidence[start:stop].copy())
        self.after = (np.array(points, float), np.array(confidence, float))

    def apply(self, which) -> None:
        self.project.set_detected(self.start, *which, edited=True)


class DragEdit(SetFrameEdit):
    """A landmark drag; the frames the tracker re-tracks after it join the same step
    (:meth:`attach`), so one undo restores the frame and every re-tracked frame."""

    def __init__(self, *args) -> None:
        super().__init__(*args)
        self.retracked: Retracked | None = None

    def attach(self, retracked: Retracked) -> None:
        """Add re-tracked frames to this (already done) step and apply them."""
        self.retracked = retracked
        retracked.apply(retracked.after)

    def redo(self) -> None:
        if self.retracked is not None:
            self.retracked.apply(self.retracked.after)
        super().redo()

    def undo(self) -> None:
        if self.retracked is not None:
            self.retracked.apply(self.retracked.before)
        super().undo()


class RetrackCommand(QUndoCommand):
    """Re-tracked frames as their own step (the drag was no longer the newest step)."""

    def __init__(self, retracked: Retracked, text: str) -> None:
        super().__init__(text)
        self.retracked = retracked

    def redo(self) -> None:
        self.retracked.apply(self.retracked.after)

    def undo(self) -> None:
        self.retracked.apply(self.retracked.before)


def move_landmark(stack: QUndoStack, project: Project, t: int, start: np.ndarray, end) -> DragEdit:
    """Push one step for a finished landmark drag (``start``, ``end`` (68, 2)); returns it,
    so the re-tracked later frames can join it (:meth:`DragEdit.attach`)."""
    before = project.landmark_edits.get(t)
    command = DragEdit(project, t, "landmarks", before, end, f"Move landmark (frame {t})")
    stack.push(command)
    return command


def add_retracked(stack: QUndoStack, command: DragEdit, start: int, points, confidence) -> bool:
    """Apply re-tracked landmarks (m, 68, 2) of frames ``start..`` after ``command``'s drag.

    They join the drag's undo step while it is the newest step; otherwise they become a
    step of their own. Returns False (nothing applied) when the drag is no longer in
    effect (undone meanwhile): the results were computed from a correction that is gone.
    """
    project = command.project
    current = project.landmark_edits.get(command.t)
    if current is None or not np.array_equal(current, command.after) or not len(points):
        return False
    retracked = Retracked(project, start, points, confidence)
    top = stack.command(stack.index() - 1) if stack.index() > 0 else None
    if top is command:
        command.attach(retracked)
    else:
        stop = start + len(points) - 1
        stack.push(RetrackCommand(retracked, f"Re-track frames {start}-{stop}"))
    return True


def place_forehead(stack: QUndoStack, project: Project, t: int, points: np.ndarray) -> None:
    """Push one step for placing or dragging the forehead points (7, 2) on frame ``t``."""
    before = project.forehead_edits.get(t)
    stack.push(SetFrameEdit(project, t, "forehead", before, points, f"Forehead (frame {t})"))


def copy_landmarks(stack: QUndoStack, project: Project, t: int, source: int) -> bool:
    """Copy frame ``source``'s landmarks onto frame ``t``; False when the source has none."""
    if not 0 <= source < project.frame_count:
        return False
    pts = project.landmarks(source)
    if np.isnan(pts).all():
        return False
    before = project.landmark_edits.get(t)
    stack.push(SetFrameEdit(project, t, "landmarks", before, pts, f"Copy landmarks {source}->{t}"))
    return True


def revert_frame(stack: QUndoStack, project: Project, t: int) -> bool:
    """Drop frame ``t``'s hand edits (landmarks and forehead) as one undo step."""
    lm, fh = project.landmark_edits.get(t), project.forehead_edits.get(t)
    if lm is None and fh is None:
        return False
    stack.beginMacro(f"Revert frame {t}")
    if lm is not None:
        stack.push(SetFrameEdit(project, t, "landmarks", lm, None, "revert landmarks"))
    if fh is not None:
        stack.push(SetFrameEdit(project, t, "forehead", fh, None, "revert forehead"))
    stack.endMacro()
    return True
