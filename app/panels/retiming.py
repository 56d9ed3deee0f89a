"""How replacement retimed its source: the time-warp path as a plot, and the fold guard's note.

:class:`RetimingPanel` takes a mode's report (``PreviewResult.report``, from
:func:`app.workers.engine.mode_report` on the preview worker) and shows

- for replacement, the source frame shown at every target frame (``retime_map`` (T,) int,
  the frames with both faces ``retime_ok`` (T,) bool) as a pyqtgraph curve, with the
  identity shifted by the mean offset dashed beside it and the note "mean offset +x frames
  (range a .. b)" (``retime_note``); the plot is hidden for the other modes;
- for every mode, the fold guard's note (``guard_note``: how many of the frames seen so far
  were limited so the warp does not fold, and by how much).
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget


class RetimingPanel(QWidget):
    """The retiming plot (replacement only) and the fold guard's note (every mode)."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plot = pg.PlotWidget()
        self.plot.setObjectName("retiming_plot")
        self.plot.setMinimumHeight(150)
        self.plot.setLabel("bottom", "target frame")
        self.plot.setLabel("left", "source frame")
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.path = self.plot.plot([], [], pen=pg.mkPen((80, 160, 255), width=2))
        self.mean_line = self.plot.plot(
            [], [], pen=pg.mkPen((200, 200, 200), width=1, style=Qt.PenStyle.DashLine)
        )
        self.retime_label = QLabel()
        self.retime_label.setObjectName("retime_note")
        self.retime_label.setWordWrap(True)
        self.guard_label = QLabel()
        self.guard_label.setObjectName("guard_note")
        self.guard_label.setWordWrap(True)
        for w in (self.plot, self.retime_label, self.guard_label):
            layout.addWidget(w)
        self.set_report(None)

    def set_report(self, report: dict | None) -> None:
        """Show a mode report (None or {}: nothing to show)."""
        report = report or {}
        path = report.get("retime_map")
        ok = report.get("retime_ok")
        shown = path is not None and ok is not None and np.any(ok)
        self.plot.setVisible(bool(shown))
        self.retime_label.setVisible(bool(shown))
        if shown:
            t = np.flatnonzero(ok)
            s = np.asarray(path)[t]
            self.path.setData(t.astype(float), s.astype(float))
            mean = float(np.mean(s - t))
            self.mean_line.setData([float(t[0]), float(t[-1])],
                                   [t[0] + mean, t[-1] + mean])  # fmt: skip
            self.retime_label.setText(report.get("retime_note") or "")
        else:
            self.path.setData([], [])
            self.mean_line.setData([], [])
        note = report.get("guard_note")
        self.guard_label.setText(f"fold guard: {note}" if note else "")
        self.guard_label.setVisible(bool(note))
        self.setVisible(bool(shown or note))

    def path_data(self) -> tuple[np.ndarray, np.ndarray]:
        """(target frames, source frames) of the curve shown (for tests and tooltips)."""
        x, y = self.path.getData()
        return (np.array([]), np.array([])) if x is None else (np.asarray(x), np.asarray(y))
