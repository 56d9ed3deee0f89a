"""Undoable edits: one QUndoCommand per user action (a whole drag is one step).

Commands store the frame's state before and after, so undo and redo are exact whatever
happened in between (analysis results arriving, other frames being edited).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtGui import QUndoCommand, QUndoStack

from app.project import Project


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


def move_landmark(stack: QUndoStack, project: Project, t: int, start: np.ndarray, end) -> None:
    """Push one step for a finished landmark drag: ``start`` and ``end`` are (68, 2)."""
    before = project.landmark_edits.get(t)
    stack.push(SetFrameEdit(project, t, "landmarks", before, end, f"Move landmark (frame {t})"))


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
