"""Graphics items drawn over the frame: landmarks, targets with arrows, face region,
forehead points and the lattice grid. Each one is a plain QGraphicsItem the viewer can hide.

Items take numpy arrays of ``(x, y)`` pixel coordinates in the frame's scene coordinates (the
frame pixmap sits at the scene origin, one scene unit per pixel).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import QGraphicsItem, QGraphicsObject, QGraphicsPathItem

# iBUG 68 outline: the jaw (0-16) and the brows (17-26) bound the face region used for
# display when no forehead points exist; with forehead points the region reaches the hairline.
JAW = list(range(0, 17))
BROWS_REVERSED = list(range(26, 16, -1))


def _finite(points: np.ndarray | None) -> np.ndarray:
    if points is None or len(points) == 0:
        return np.zeros((0, 2))
    points = np.asarray(points, float)
    return points[np.isfinite(points).all(axis=1)]


def _cosmetic_pen(colour: str, width: float = 1.5) -> QPen:
    # Cosmetic pens keep their width in screen pixels at any zoom.
    pen = QPen(QColor(colour), width)
    pen.setCosmetic(True)
    return pen


class ArrowsOverlay(QGraphicsPathItem):
    """Arrows from the detected landmarks ``Q`` to the edited targets ``P`` (both (K, 2))."""

    def __init__(self) -> None:
        super().__init__()
        self.setPen(_cosmetic_pen("#ffd23f", 1.2))
        self.setZValue(3)

    def set_points(self, q: np.ndarray | None, p: np.ndarray | None) -> None:
        path = QPainterPath()
        if q is not None and p is not None and len(q) == len(p):
            ok = np.isfinite(q).all(axis=1) & np.isfinite(p).all(axis=1)
            # Python floats: PySide6 must never see numpy scalars (refcount trouble).
            for (x0, y0), (x1, y1) in zip(q[ok].tolist(), p[ok].tolist(), strict=True):
                path.moveTo(x0, y0)
                path.lineTo(x1, y1)
                dx, dy = x1 - x0, y1 - y0
                length = (dx * dx + dy * dy) ** 0.5
                if length > 0.5:
                    # Arrow head, 2 px long in frame pixels, at the target end.
                    k = min(2.0, length) / length
                    dx, dy = dx * k, dy * k
                    nx, ny = -dy * 0.5, dx * 0.5
                    path.moveTo(x1 - dx + nx, y1 - dy + ny)
                    path.lineTo(x1, y1)
                    path.lineTo(x1 - dx - nx, y1 - dy - ny)
                # Target marker.
                path.addEllipse(QPointF(x1, y1), 0.9, 0.9)
        self.setPath(path)


class RegionOverlay(QGraphicsPathItem):
    """The face region outline: jaw, then forehead points (or brows) back to the start."""

    def __init__(self) -> None:
        super().__init__()
        self.setPen(_cosmetic_pen("#4fc3f7", 1.5))
        self.setBrush(QBrush(QColor(79, 195, 247, 30)))
        self.setZValue(1)

    def set_points(self, landmarks: np.ndarray | None, forehead: np.ndarray | None) -> None:
        path = QPainterPath()
        if landmarks is not None and np.isfinite(landmarks[JAW]).all():
            top = _finite(forehead)
            # Forehead points run left to right; the outline goes jaw (left->right) then back.
            top = top[::-1] if len(top) >= 3 else landmarks[BROWS_REVERSED]
            outline = np.vstack([landmarks[JAW], top]).tolist()
            path.moveTo(*outline[0])
            for x, y in outline[1:]:
                path.lineTo(x, y)
            path.closeSubpath()
        self.setPath(path)


class LatticeOverlay(QGraphicsPathItem):
    """The finest B-spline lattice: control node (a, b) sits at ((b-1)s, (a-1)s) pixels."""

    def __init__(self) -> None:
        super().__init__()
        pen = _cosmetic_pen("#ffffff", 0.6)
        pen.setColor(QColor(255, 255, 255, 70))
        self.setPen(pen)
        self.setZValue(0.5)

    def set_grid(self, shape: tuple[int, int] | None, spacing: float, field=None) -> None:
        """Draw an ``shape = (m, n)`` lattice with ``spacing`` px; if ``field`` (2, H, W) is
        given the nodes are moved by minus the backward displacement, so the grid shows
        where the warp carries it."""
        if not self.isVisible():
            # Hidden (the default): drawn when shown. Building the path costs ~8 ms of the
            # GUI thread at 720p, paid on every preview otherwise.
            self._pending, self._drawn = (shape, spacing, field), None
            return
        self._pending = None
        key = (shape, spacing) if field is None else None
        if key is not None and key == getattr(self, "_drawn", None):
            return  # the same flat grid: ~17 ms a frame at 720p saved during playback
        self._drawn = key
        path = QPainterPath()
        if shape is not None:
            m, n = shape
            xs = (np.arange(n) - 1) * spacing
            ys = (np.arange(m) - 1) * spacing
            gx, gy = np.meshgrid(xs, ys)
            if field is not None:
                h, w = field.shape[1:]
                ix = np.clip(np.round(gx).astype(int), 0, w - 1)
                iy = np.clip(np.round(gy).astype(int), 0, h - 1)
                gx = gx - field[0][iy, ix]
                gy = gy - field[1][iy, ix]
            for xs, ys in ((gx, gy), (gx.T, gy.T)):  # rows, then columns
                for row_x, row_y in zip(xs.tolist(), ys.tolist(), strict=True):
                    path.moveTo(row_x[0], row_y[0])
                    for x, y in zip(row_x[1:], row_y[1:], strict=True):
                        path.lineTo(x, y)
        self.setPath(path)

    def itemChange(self, change, value):  # noqa: N802 (Qt API)
        if change == QGraphicsItem.GraphicsItemChange.ItemVisibleHasChanged and value:
            pending = getattr(self, "_pending", None)
            if pending is not None:
                self.set_grid(*pending)
        return super().itemChange(change, value)


class PointsEditor(QGraphicsObject):
    """Editable points: draws them and lets the user drag one with the mouse.

    A drag emits ``drag_finished(index, start_points, end_points)`` once, at release, so
    a whole stroke becomes one undo step; ``moved`` fires during the drag for live feedback.
    """

    drag_finished = Signal(int, object, object)
    moved = Signal(int, float, float)

    def __init__(self, colour: str, radius: float = 2.0, parent: QObject | None = None) -> None:
        super().__init__()
        self.points = np.zeros((0, 2))
        self.colour = QColor(colour)
        self.radius = radius  # screen pixels: the same size at any zoom and frame size
        self.editable = False
        self._drag: int | None = None
        self._start: np.ndarray | None = None
        self.setZValue(4)
        self.setAcceptedMouseButtons(Qt.MouseButton.LeftButton)

    def set_points(self, points: np.ndarray | None) -> None:
        self.prepareGeometryChange()
        self.points = np.zeros((0, 2)) if points is None else np.array(points, float)
        self.update()

    def view_scale(self) -> float:
        """Screen pixels per frame pixel in the view showing this item (1 when none)."""
        views = self.scene().views() if self.scene() is not None else []
        if not views:
            return 1.0
        t = views[0].transform()
        return max(abs(t.m11() * t.m22() - t.m12() * t.m21()) ** 0.5, 1e-6)

    def scene_radius(self) -> float:
        """The handle radius in frame pixels at the current zoom."""
        return self.radius / self.view_scale()

    def rescaled(self) -> None:
        """The view's zoom changed: the handles' extent in frame pixels did too."""
        self.prepareGeometryChange()
        self.update()

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt API)
        pts = _finite(self.points)
        if len(pts) == 0:
            return QRectF()
        r = self.scene_radius() * 3
        x0, y0 = (pts.min(axis=0) - r).tolist()
        x1, y1 = (pts.max(axis=0) + r).tolist()
        return QRectF(x0, y0, x1 - x0, y1 - y0)

    def paint(self, painter: QPainter, option, widget=None) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setPen(_cosmetic_pen("#000000", 0.8))
        painter.setBrush(QBrush(self.colour))
        radius = self.scene_radius()
        for i, (x, y) in enumerate(self.points.tolist()):
            if np.isfinite(x) and np.isfinite(y):
                r = radius * (1.6 if i == self._drag else 1.0)
                painter.drawEllipse(QPointF(x, y), r, r)

    def nearest(self, x: float, y: float, max_dist: float) -> int | None:
        """Index of the point nearest to ``(x, y)`` within ``max_dist`` pixels, else None."""
        if len(self.points) == 0:
            return None
        d = np.hypot(self.points[:, 0] - x, self.points[:, 1] - y)
        d = np.where(np.isfinite(d), d, np.inf)
        i = int(np.argmin(d))
        return i if d[i] <= max_dist else None

    def mousePressEvent(self, event) -> None:  # noqa: N802
        pos = event.pos()
        i = self.nearest(pos.x(), pos.y(), self.scene_radius() * 3) if self.editable else None
        if i is None:
            event.ignore()
            return
        self._drag, self._start = i, self.points.copy()
        event.accept()

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self._drag is None:
            return
        self.prepareGeometryChange()
        self.points[self._drag] = (event.pos().x(), event.pos().y())
        self.moved.emit(self._drag, event.pos().x(), event.pos().y())
        self.update()

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        if self._drag is None:
            return
        i, start = self._drag, self._start
        self._drag, self._start = None, None
        if not np.array_equal(start, self.points):
            self.drag_finished.emit(i, start, self.points.copy())
        self.update()


def make_overlays() -> dict[str, QGraphicsItem]:
    """The named overlays the viewer shows; names are the toggles' keys."""
    landmarks = PointsEditor("#66ff66", 4.0)  # screen pixels
    forehead = PointsEditor("#ff66cc", 5.0)
    return {
        "landmarks": landmarks,
        "targets": ArrowsOverlay(),
        "region": RegionOverlay(),
        "forehead": forehead,
        "lattice": LatticeOverlay(),
    }
