"""The window's status bar: temporary messages in a label of their own.

``QStatusBar.showMessage`` draws its text over the bar's left (non-permanent) widgets and is
meant to hide them meanwhile; after an export the frame/timecode label stayed visible
under the message and both texts overlapped (issue 10). Here a message goes to
:attr:`StatusBar.message_label`, right of the frame label, elided to the space left (the
whole text in its tooltip); ``showMessage``, ``clearMessage`` and ``currentMessage`` keep
QStatusBar's signatures, so callers are unchanged.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, QTimer
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import QLabel, QSizePolicy, QStatusBar


class ElidedLabel(QLabel):
    """A one-line label that takes the width it is given and elides its text to it."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt API)
        painter = QPainter(self)
        rect = self.contentsRect()
        text = self.fontMetrics().elidedText(self.text(), Qt.TextElideMode.ElideRight,
                                             rect.width())  # fmt: skip
        painter.drawText(
            rect, int(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter), text
        )


class StatusBar(QStatusBar):
    """QStatusBar whose temporary messages never cover its widgets (see the module)."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.message_label = ElidedLabel()
        self.message_label.setObjectName("status_message")
        self.message_label.setContentsMargins(12, 0, 0, 0)  # apart from the frame label
        self.addWidget(self.message_label, 1)
        self._text = ""
        self._timer = QTimer(self, singleShot=True)
        self._timer.timeout.connect(self.clearMessage)

    def showMessage(self, text: str, timeout: int = 0) -> None:  # noqa: N802 (Qt API)
        """Show ``text`` until the next message, or for ``timeout`` ms when > 0."""
        self._text = str(text)
        self.message_label.setText(self._text)
        self.message_label.setToolTip(self._text)
        if timeout > 0:
            self._timer.start(int(timeout))
        else:
            self._timer.stop()
        self.messageChanged.emit(self._text)

    def clearMessage(self) -> None:  # noqa: N802 (Qt API)
        self._timer.stop()
        if self._text:
            self._text = ""
            self.message_label.setText("")
            self.message_label.setToolTip("")
            self.messageChanged.emit("")

    def currentMessage(self) -> str:  # noqa: N802 (Qt API)
        return self._text
