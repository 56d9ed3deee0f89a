"""Landmark editing controls: drag to correct, copy from a neighbour, revert, forehead mode."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import QCheckBox, QGridLayout, QLabel, QPushButton, QWidget

from app.project.model import Project


class EditingPanel(QWidget):
    """Buttons emit requests; the window turns them into undo commands."""

    copy_requested = Signal(int)  # -1 previous frame, +1 next frame
    revert_requested = Signal()
    forehead_mode_toggled = Signal(bool)
    edit_mode_toggled = Signal(bool)

    def __init__(self, project: Project, parent=None) -> None:
        super().__init__(parent)
        self.project = project
        # frame -> ((68, 2) points, confidence) of a face-box fit: its landmarks are hand
        # placed, the detection's confidence (0 on a frame without a face) does not apply.
        self.box_fits: dict[int, tuple[np.ndarray, float]] = {}
        project.clip_changed.connect(self.box_fits.clear)
        grid = QGridLayout(self)
        self.edit = QCheckBox("drag landmarks to correct them")
        self.edit.setChecked(True)
        self.edit.toggled.connect(self.edit_mode_toggled)
        self.forehead = QCheckBox("forehead mode: click 7 points, hairline left to right")
        self.forehead.setObjectName("forehead_mode")
        self.forehead.toggled.connect(self.forehead_mode_toggled)
        prev_b = QPushButton("Copy from previous")
        next_b = QPushButton("Copy from next")
        revert = QPushButton("Revert frame")
        prev_b.clicked.connect(lambda: self.copy_requested.emit(-1))
        next_b.clicked.connect(lambda: self.copy_requested.emit(1))
        revert.clicked.connect(self.revert_requested)
        self.info = QLabel("")
        self.info.setWordWrap(True)
        grid.addWidget(self.edit, 0, 0, 1, 3)
        grid.addWidget(self.forehead, 1, 0, 1, 3)
        grid.addWidget(prev_b, 2, 0)
        grid.addWidget(next_b, 2, 1)
        grid.addWidget(revert, 2, 2)
        grid.addWidget(self.info, 3, 0, 1, 3)
        project.frame_changed.connect(self._refresh)
        project.edits_changed.connect(self._refresh)
        project.landmarks_changed.connect(lambda *_: self._refresh())

    def set_box_fit(self, t: int, points: np.ndarray, confidence: float) -> None:
        """Frame ``t``'s landmarks come from a face-box fit of this ``confidence``."""
        self.box_fits[int(t)] = (np.array(points, float), float(confidence))
        self._refresh()

    def _refresh(self, *_) -> None:
        p = self.project
        if p.frame_count == 0:
            return
        t = p.current_frame
        parts = [f"frame {t}"]
        edit = p.landmark_edits.get(t)
        if edit is not None:
            box = self.box_fits.get(t)
            if box is not None and np.array_equal(box[0], edit, equal_nan=True):
                parts.append(f"landmarks fitted to a face box, confidence {box[1]:.2f}")
            else:
                parts.append("landmarks corrected by hand (confidence: manual)")
        elif not p.analysed[t]:
            parts.append("landmarks not analysed yet")
        elif t in p.no_face_frames():
            parts.append("no face found")
        else:
            parts.append(f"confidence {p.confidence[t]:.2f}")
        if t in p.forehead_edits:
            parts.append("forehead placed by hand")
        self.info.setText(" · ".join(parts))
