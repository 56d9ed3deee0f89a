"""Drawing a face box on the viewer: on a frame where no face was found (or after Edit >
Draw face box) a drag draws a rectangle around the face, which seeds the tracker there.

:class:`BoxDrawer` is the viewer's rubber band: ``press``/``move``/``release`` take scene
points and the finished box is reported as ``drawn(x0, y0, x1, y1)`` (frame pixels).
"""

from __future__ import annotations

from PySide6.QtCore import QObject, QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPen
from PySide6.QtWidgets import QGraphicsRectItem, QGraphicsScene

COLOUR = QColor("#ffd54f")


class BoxDrawer(QObject):
    """A rubber-band rectangle in ``scene``; ``active`` says whether a drag draws one."""

    drawn = Signal(float, float, float, float)

    def __init__(self, scene: QGraphicsScene, parent=None) -> None:
        super().__init__(parent)
        self.active = False
        self.start: QPointF | None = None
        self.item = QGraphicsRectItem()
        pen = QPen(COLOUR, 2, Qt.PenStyle.DashLine)
        pen.setCosmetic(True)
        self.item.setPen(pen)
        self.item.setZValue(20)
        self.item.hide()
        scene.addItem(self.item)

    @property
    def drawing(self) -> bool:
        return self.start is not None

    def press(self, pos: QPointF) -> None:
        self.start = QPointF(pos)
        self.item.setRect(QRectF(pos, pos))
        self.item.show()

    def move(self, pos: QPointF) -> None:
        if self.start is not None:
            self.item.setRect(QRectF(self.start, pos).normalized())

    def release(self, pos: QPointF) -> None:
        if self.start is None:
            return
        rect = QRectF(self.start, pos).normalized()
        self.start = None
        self.item.setRect(rect)
        self.drawn.emit(rect.left(), rect.top(), rect.right(), rect.bottom())

    def clear(self) -> None:
        """Hide the last box (its face was fitted, or the frame changed)."""
        self.start = None
        self.item.hide()
