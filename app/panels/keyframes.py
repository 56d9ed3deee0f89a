"""Keyframes of the mode's strength parameter (expression c, beauty strength), so an edit
can fade in or out over a shot; the keys show as diamonds on the timeline.

"Set key" stores the mode's slider value at the playhead (or changes the key there);
"Remove key" deletes the key at the playhead; the ramp (linear or ease) is the one out of
the key; a diamond dragged on the timeline moves its key. Each is one undo step. The preview, the render cache and the export all follow the keys
(:mod:`tssw.keyframes`).
"""

from __future__ import annotations

from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import (
    QComboBox,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
)

from app.project import undo_params
from app.project.model import Project
from tssw.keyframes import NEUTRAL, RAMPS

#: The keyframable parameter of each mode.
KEYED = {mode: param for mode, param in NEUTRAL}


class KeyframePanel(QGroupBox):
    """Set and remove keys of the current mode's parameter at the playhead."""

    def __init__(self, project: Project, stack: QUndoStack, parent=None) -> None:
        super().__init__("Keyframes", parent)
        self.project, self.stack = project, stack
        box = QVBoxLayout(self)
        row = QHBoxLayout()
        self.set_key = QPushButton("Set key")
        self.set_key.setToolTip("Keyframe the slider's value at the playhead (the edit ramps "
                                "between keys; before the first and after the last it holds)")  # fmt: skip
        self.remove_key = QPushButton("Remove key")
        self.remove_key.setToolTip("Remove the key at the playhead")
        self.ramp = QComboBox()
        self.ramp.addItems(RAMPS)
        self.ramp.setToolTip("The ramp from this key to the next: linear, or ease in and out")
        for w in (self.set_key, self.ramp, self.remove_key):
            row.addWidget(w)
        box.addLayout(row)
        self.keys_label = QLabel("")
        self.keys_label.setWordWrap(True)
        box.addWidget(self.keys_label)
        self.set_key.clicked.connect(self._set)
        self.remove_key.clicked.connect(self._remove)
        for sig in (project.keyframes_changed, project.mode_changed, project.frame_changed,
                    project.clip_changed):  # fmt: skip
            sig.connect(self.refresh)
        self.refresh()

    def param(self) -> str | None:
        return KEYED.get(self.project.mode)

    def _set(self) -> None:
        p, param = self.project, self.param()
        if param is None or p.info is None:
            return
        try:
            undo_params.set_key(self.stack, p, p.mode, param, p.current_frame,
                                float(p.mode_params[p.mode][param]),
                                self.ramp.currentText())  # fmt: skip
        except ValueError as exc:
            self.keys_label.setText(str(exc))

    def _remove(self) -> None:
        p, param = self.project, self.param()
        if param is not None:
            undo_params.remove_key(self.stack, p, p.mode, param, p.current_frame)

    def refresh(self, *_) -> None:
        p, param = self.project, self.param()
        usable = param is not None and p.info is not None
        self.set_key.setEnabled(usable)
        self.ramp.setEnabled(usable)
        if param is None:
            self.remove_key.setEnabled(False)
            self.keys_label.setText(f"{p.mode}: nothing to keyframe")
            return
        keys = p.keys(p.mode, param)
        here = [k for k in keys if k[0] == p.current_frame]
        self.remove_key.setEnabled(bool(here))
        self.set_key.setText("Update key" if here else "Set key")
        if here:
            self.ramp.setCurrentText(here[0][2])
        text = "  ·  ".join(f"{t}: {v:.2f} {r}" for t, v, r in keys)
        self.keys_label.setText(f"{param} keys: {text}" if keys else f"{param}: no keys")
