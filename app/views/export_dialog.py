"""Export settings (file, range, quality, size; the last ones remembered) and the export's
progress in the status bar, so the editor stays usable while it runs.

``ExportSettings`` is a plain value; ``ExportDialog`` edits one (OK / Cancel) and
``load_settings`` / ``save_settings`` keep the last one in QSettings. ``ExportProgress``
is the status-bar widget of a running export: a bar with frame count and time left, and a
Cancel button.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QWidget,
)

SCALES = (1.0, 0.75, 0.5, 0.25)


@dataclass
class ExportSettings:
    """``path`` of the .mp4; ``use_range`` exports the in/out range only; ``crf`` the x264
    quality (0 lossless, 18 visually transparent, 51 worst); ``scale`` of the frame size."""

    path: str = ""
    use_range: bool = False
    crf: int = 18
    scale: float = 1.0

    def size(self, width: int, height: int) -> tuple[int, int] | None:
        """Output (width, height), even, or None for the source's size."""
        if self.scale >= 1.0:
            return None
        return (
            max(2, round(width * self.scale / 2) * 2),
            max(2, round(height * self.scale / 2) * 2),
        )


def load_settings(store) -> ExportSettings:
    """The last export's settings from QSettings ``store`` (defaults when none)."""
    s = ExportSettings()
    try:
        s.crf = int(store.value("export/crf", s.crf))
        s.scale = float(store.value("export/scale", s.scale))
        s.use_range = str(store.value("export/use_range", "false")).lower() == "true"
    except (TypeError, ValueError):
        return ExportSettings()
    s.crf = min(max(s.crf, 0), 51)
    s.scale = s.scale if s.scale in SCALES else 1.0
    return s


def save_settings(store, s: ExportSettings) -> None:
    store.setValue("export/crf", int(s.crf))
    store.setValue("export/scale", float(s.scale))
    store.setValue("export/use_range", "true" if s.use_range else "false")
    store.setValue("export/folder", os.path.dirname(os.path.abspath(s.path)))


class ExportDialog(QDialog):
    """Choose where and how to export; ``settings()`` is the user's choice after OK."""

    def __init__(self, parent, settings: ExportSettings, size: tuple[int, int],
                 in_out: tuple[int, int] | None, frame_count: int) -> None:  # fmt: skip
        super().__init__(parent)
        self.setWindowTitle("Export video")
        form = QFormLayout(self)
        row = QWidget()
        line = QHBoxLayout(row)
        line.setContentsMargins(0, 0, 0, 0)
        self.path = QLineEdit(settings.path)
        self.path.setMinimumWidth(380)
        browse = QPushButton("Browse...")
        browse.clicked.connect(self._browse)
        line.addWidget(self.path, 1)
        line.addWidget(browse)
        form.addRow("File", row)
        self.range = QComboBox()
        self.range.addItem(f"Whole clip ({frame_count} frames)", False)
        if in_out is not None:
            a, b = in_out
            self.range.addItem(f"In/out range, frames {a}-{b} ({b - a + 1} frames)", True)
            self.range.setCurrentIndex(1 if settings.use_range else 0)
        self.range.setToolTip("Export the whole clip or only the marked in/out range (I / O)")
        form.addRow("Range", self.range)
        self.crf = QSpinBox()
        self.crf.setRange(0, 51)
        self.crf.setValue(settings.crf)
        self.crf.setToolTip("H.264 constant rate factor: 0 lossless, 18 visually transparent, "
                            "23 x264's default; higher is smaller and worse")  # fmt: skip
        form.addRow("Quality (CRF)", self.crf)
        self.scale = QComboBox()
        w, h = size
        for k in SCALES:
            ow, oh = ExportSettings(scale=k).size(w, h) or (w, h)
            self.scale.addItem(f"{int(100 * k)}%  ({ow}x{oh})", k)
        self.scale.setCurrentIndex(SCALES.index(settings.scale))
        form.addRow("Size", self.scale)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.button(QDialogButtonBox.StandardButton.Ok).setText("Export")
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

    def _browse(self) -> None:
        out, _ = QFileDialog.getSaveFileName(self, "Export video", self.path.text(),
                                             "MP4 video (*.mp4)")  # fmt: skip
        if out:
            self.path.setText(out)

    def settings(self) -> ExportSettings:
        return ExportSettings(
            path=self.path.text().strip(),
            use_range=bool(self.range.currentData()),
            crf=int(self.crf.value()),
            scale=float(self.scale.currentData()),
        )


class ExportProgress(QWidget):
    """Status-bar widget of a running export: "export 120 / 282 · 0:12 left" and Cancel."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        line = QHBoxLayout(self)
        line.setContentsMargins(0, 0, 0, 0)
        self.label = QLabel("exporting")
        self.bar = QProgressBar()
        self.bar.setMaximumWidth(160)
        self.bar.setTextVisible(False)
        self.cancel = QPushButton("Cancel export")
        self.cancel.setToolTip("Stop the export; nothing is written")
        for w in (self.label, self.bar, self.cancel):
            line.addWidget(w)

    def show_progress(self, done: int, total: int, seconds_left: float) -> None:
        left = seconds_left
        eta = "" if left != left else f" · {int(left) // 60}:{int(left) % 60:02d} left"
        self.label.setText(f"export {done} / {total}{eta}")
        self.bar.setRange(0, max(total, 1))
        self.bar.setValue(done)
