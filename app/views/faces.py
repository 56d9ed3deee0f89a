"""The faces the tracker found in the shown frame, outlined with their track ids.

Clicking another face's outline picks it (``picked(track_id)``): the window makes it the
project's tracked face. The chosen face's outline says when its fit is of low confidence
(a hand over the mouth, a profile), so a wrong fit is seen before it is exported.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QColor, QFont, QPainterPath, QPen
from PySide6.QtWidgets import QGraphicsObject

LOW_CONFIDENCE = 0.5


class FacesOverlay(QGraphicsObject):
    """Boxes around every tracked face of one frame.

    ``set_faces(faces, chosen, confidence)``: ``faces`` maps track id -> (68, 2) points;
    ``chosen`` is the track the project follows; ``confidence`` its fit's, in [0, 1].
    """

    picked = Signal(int)

    def __init__(self) -> None:
        super().__init__()
        self.setZValue(4)
        self.boxes: list[tuple[int, QRectF]] = []
        self.chosen: int | None = None
        self.confidence = 1.0
        self.setAcceptedMouseButtons(Qt.MouseButton.LeftButton)

    def set_faces(self, faces: dict, chosen: int | None, confidence: float) -> None:
        self.prepareGeometryChange()
        self.boxes = []
        for tid, pts in sorted((faces or {}).items()):
            pts = np.asarray(pts, float)
            ok = np.isfinite(pts).all(axis=1)
            if ok.sum() < 3:
                continue
            (x0, y0), (x1, y1) = pts[ok].min(axis=0), pts[ok].max(axis=0)
            pad = 0.12 * max(x1 - x0, y1 - y0)
            self.boxes.append((int(tid), QRectF(x0 - pad, y0 - 2 * pad, x1 - x0 + 2 * pad,
                                                y1 - y0 + 3 * pad)))  # fmt: skip
        self.chosen = chosen
        self.confidence = float(confidence) if np.isfinite(confidence) else 1.0
        self.update()

    @property
    def low(self) -> bool:
        return self.confidence < LOW_CONFIDENCE

    def _shown(self) -> list[tuple[int, QRectF]]:
        # One face of good confidence needs no outline; several, or a doubtful fit, do.
        return self.boxes if len(self.boxes) > 1 or self.low else []

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt API)
        rect = QRectF()
        for _, box in self._shown():
            rect = rect.united(box.adjusted(-2, -30, 2, 2))
        return rect

    def shape(self) -> QPainterPath:
        # Only the other faces take clicks: inside the chosen one, landmark drags and
        # panning work as before.
        path = QPainterPath()
        for tid, box in self._shown():
            if tid != self.chosen:
                path.addRect(box)
        return path

    def paint(self, painter, option, widget=None) -> None:
        font = QFont()
        font.setPixelSize(12)
        painter.setFont(font)
        for tid, box in self._shown():
            mine = tid == self.chosen
            colour = QColor("#ff9800" if mine and self.low else "#4dd0e1" if mine else "#ffffff")
            pen = QPen(colour, 2 if mine else 1.5)
            pen.setCosmetic(True)
            if not mine:
                pen.setStyle(Qt.PenStyle.DashLine)
            painter.setPen(pen)
            painter.drawRect(box)
            label = f"face {tid}"
            if mine:
                label += " (edited)"
                if self.low:
                    label += f" · low confidence {self.confidence:.2f}"
            else:
                label += " · click to edit this face"
            painter.drawText(box.topLeft() + QRectF(0, -16, 0, 0).topLeft(), label)

    def track_at(self, x: float, y: float) -> int | None:
        """The id of the (not chosen) face whose outline holds scene point ``(x, y)``."""
        for tid, box in self._shown():
            if tid != self.chosen and box.contains(x, y):
                return tid
        return None

    def mousePressEvent(self, event) -> None:  # noqa: N802
        tid = self.track_at(event.pos().x(), event.pos().y())
        if tid is None:
            event.ignore()
            return
        event.accept()
        self.picked.emit(tid)
