"""The render queue dock: one row per queued clip (status, progress), cancel, open output."""

from __future__ import annotations

import os

from PySide6.QtCore import QUrl
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import (
    QHBoxLayout,
    QProgressBar,
    QPushButton,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

COLUMNS = ("Clip", "Output", "Status", "Progress")


class QueueView(QWidget):
    """Shows a :class:`app.workers.render_queue.RenderQueue`; the buttons act on the
    selected row."""

    def __init__(self, queue, parent=None):
        super().__init__(parent)
        self.queue = queue
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(COLUMNS)
        self.tree.setRootIsDecorated(False)
        self.tree.setColumnWidth(0, 180)
        self.tree.setColumnWidth(1, 200)
        self.tree.setColumnWidth(2, 220)
        self.cancel_button = QPushButton("Cancel")
        self.open_button = QPushButton("Open output")
        self.cancel_button.clicked.connect(self.cancel_selected)
        self.open_button.clicked.connect(self.open_selected)
        buttons = QHBoxLayout()
        buttons.addWidget(self.cancel_button)
        buttons.addWidget(self.open_button)
        buttons.addStretch(1)
        box = QVBoxLayout(self)
        box.setContentsMargins(2, 2, 2, 2)
        box.addWidget(self.tree)
        box.addLayout(buttons)
        self.bars: list[QProgressBar] = []
        queue.added.connect(self._add_row)
        queue.changed.connect(self._update_row)
        self.tree.itemSelectionChanged.connect(self._buttons)
        self._buttons()

    def _add_row(self, row: int) -> None:
        e = self.queue.entries[row]
        item = QTreeWidgetItem([os.path.basename(e.job.input), e.job.output, e.status, ""])
        item.setToolTip(0, e.job.input)
        item.setToolTip(1, e.job.output)
        self.tree.addTopLevelItem(item)
        bar = QProgressBar()
        bar.setRange(0, 100)
        bar.setValue(0)
        self.tree.setItemWidget(item, 3, bar)
        self.bars.append(bar)

    def _update_row(self, row: int) -> None:
        e = self.queue.entries[row]
        item = self.tree.topLevelItem(row)
        if item is None:
            return
        text = e.status if not e.reason else f"{e.status}: {e.reason}"
        item.setText(2, text)
        item.setToolTip(2, text)
        bar = self.bars[row]
        if e.status == "done":
            bar.setValue(100)
        elif e.total:
            bar.setValue(int(100 * e.done / e.total))
        self._buttons()

    def selected_row(self) -> int | None:
        items = self.tree.selectedItems()
        return self.tree.indexOfTopLevelItem(items[0]) if items else None

    def _buttons(self) -> None:
        row = self.selected_row()
        e = self.queue.entries[row] if row is not None else None
        self.cancel_button.setEnabled(e is not None and e.status in ("pending", "running"))
        self.open_button.setEnabled(e is not None and os.path.isfile(e.job.output))

    def cancel_selected(self) -> None:
        row = self.selected_row()
        if row is not None:
            self.queue.cancel(row)

    def open_selected(self) -> bool:
        """Open the selected output with the desktop's player."""
        row = self.selected_row()
        if row is None or not os.path.isfile(self.queue.entries[row].job.output):
            return False
        return QDesktopServices.openUrl(QUrl.fromLocalFile(self.queue.entries[row].job.output))
