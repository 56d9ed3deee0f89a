"""The frame viewer: edited / original / split view with a draggable divider, overlays,
zoom (wheel) and pan (drag on empty space).

It shows arrays it is given and reports edits as signals; it never computes a warp.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen, QPixmap
from PySide6.QtWidgets import (
    QGraphicsItem,
    QGraphicsLineItem,
    QGraphicsPixmapItem,
    QGraphicsRectItem,
    QGraphicsScene,
    QGraphicsView,
    QLabel,
)

from app.views.face_box import BoxDrawer
from app.views.faces import FacesOverlay
from app.views.overlays import make_overlays

VIEWS = ("edited", "original", "split")


def to_pixmap(frame: np.ndarray) -> QPixmap:
    """(H, W, 3) uint8 BGR -> QPixmap (copied, so the array may be reused)."""
    frame = np.ascontiguousarray(frame)
    h, w = frame.shape[:2]
    image = QImage(frame.data, w, h, 3 * w, QImage.Format.Format_BGR888)
    return QPixmap.fromImage(image.copy())


class Divider(QGraphicsLineItem):
    """The split view's vertical divider; only moves horizontally, within the frame."""

    def __init__(self, on_move) -> None:
        super().__init__()
        pen = QPen(QColor("#ffffff"), 2)
        pen.setCosmetic(True)
        self.setPen(pen)
        self.setZValue(10)
        self.setCursor(Qt.CursorShape.SplitHCursor)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIsMovable)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemSendsGeometryChanges)
        self.width = 1.0
        self._on_move = on_move

    def shape(self):  # a wider grab area than the 2 px line
        from PySide6.QtGui import QPainterPath

        path = QPainterPath()
        line = self.line()
        path.addRect(QRectF(line.x1() - 4, line.y1(), 8, line.y2() - line.y1()))
        return path

    def itemChange(self, change, value):  # noqa: N802 (Qt API)
        if change == QGraphicsItem.GraphicsItemChange.ItemPositionChange:
            x = min(max(value.x(), 0.0), self.width)
            self._on_move(x)
            return QPointF(x, 0.0)
        return super().itemChange(change, value)


class FrameViewer(QGraphicsView):
    """Shows one frame with overlays.

    Signals
    -------
    landmark_dragged(int, object, object) : frame-independent drag of landmark ``i``:
        (index, points before (68, 2), points after (68, 2)).
    forehead_dragged(int, object, object) : the same for the 7 forehead points.
    forehead_clicked(float, float) : a click on the frame in forehead-placing mode.
    """

    landmark_dragged = Signal(int, object, object)
    forehead_dragged = Signal(int, object, object)
    forehead_clicked = Signal(float, float)
    files_dropped = Signal(list)  # local paths dropped on the viewer
    notice_clicked = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.setScene(QGraphicsScene(self))
        self.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform)
        self.setBackgroundBrush(QColor("#202124"))
        self.setDragMode(QGraphicsView.DragMode.ScrollHandDrag)
        self.setTransformationAnchor(QGraphicsView.ViewportAnchor.AnchorUnderMouse)
        self.view = "split"
        self.forehead_mode = False
        self._size = (0, 0)
        self._split_x = 0.0
        self._fit_pending = True
        # Fit mode (the default; Ctrl+0) has no scrollbars: with scrollbars "as needed" a
        # fit could make them appear, which shrinks the viewport, which re-fits, which hides
        # them again, forever (14,000 resize events in 2 s at the default window size).
        # Zooming leaves fit mode and brings the scrollbars back for panning.
        self.fitting = True
        self._fitted_size = None
        self._scrollbars(False)

        scene = self.scene()
        self.base = QGraphicsPixmapItem()  # original (or MBA when comparing)
        self.clip = QGraphicsRectItem()  # clips the edited image to the right of the divider
        self.clip.setFlag(QGraphicsItem.GraphicsItemFlag.ItemClipsChildrenToShape)
        self.clip.setPen(QPen(Qt.PenStyle.NoPen))
        self.top = QGraphicsPixmapItem(self.clip)
        self.divider = Divider(self._move_divider)
        for item in (self.base, self.clip, self.divider):
            scene.addItem(item)
        self.overlays = make_overlays()
        for item in self.overlays.values():
            scene.addItem(item)
        self.overlays["landmarks"].drag_finished.connect(self.landmark_dragged)
        self.overlays["forehead"].drag_finished.connect(self.forehead_dragged)
        self.overlays["lattice"].setVisible(False)
        self.faces = FacesOverlay()
        scene.addItem(self.faces)
        # A drag draws a face box instead of panning while box mode is on (a frame with no
        # face found, or Edit > Draw face box).
        self.box = BoxDrawer(scene, self)
        # What the mode lacks, over the frame ("Drop a face photo here or click to choose").
        self.notice = QLabel(self)
        self.notice.setObjectName("viewer_notice")
        self.notice.setWordWrap(True)
        self.notice.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.notice.setStyleSheet(
            "QLabel { background: rgba(20, 20, 20, 200); color: #ffd54f; padding: 10px;"
            " border: 1px solid #ffd54f; border-radius: 6px; font-size: 13px; }"
        )
        self.notice.setCursor(Qt.CursorShape.PointingHandCursor)
        self.notice.mousePressEvent = lambda _e: self.notice_clicked.emit()
        self.notice.hide()
        self.setAcceptDrops(True)
        self.viewport().setAcceptDrops(True)

    # ---- content -----------------------------------------------------------------------
    def set_frames(self, original: np.ndarray, edited: np.ndarray | None) -> None:
        """Show ``original`` and ``edited`` (each (H, W, 3) uint8 BGR; edited may be None
        while the preview is not computed yet, then the original shows on both sides)."""
        h, w = original.shape[:2]
        if (h, w) != self._size:
            self._size = (h, w)
            self._split_x = w / 2
            self.scene().setSceneRect(QRectF(-w * 0.05, -h * 0.05, w * 1.1, h * 1.1))
            self.divider.width = float(w)
            self.divider.setLine(0, 0, 0, h)
            self.divider.setPos(self._split_x, 0)
            self._fit_pending = True
        # A new preview of the frame on screen (a slider move) brings the same original
        # array: its pixmap is kept, not converted again (~3 ms of the GUI thread at 720p).
        if original is not getattr(self, "_base_array", None):
            self._base_array = original
            self._base_pixmap = to_pixmap(original)
        self.base.setPixmap(self._base_pixmap)
        self.top.setPixmap(self._base_pixmap if edited is None else to_pixmap(edited))
        self._apply_view()
        if self._fit_pending and self.isVisible():
            self.fit()

    def set_view(self, view: str) -> None:
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}")
        self.view = view
        self._apply_view()

    def set_notice(self, text: str) -> None:
        """Show ``text`` over the frame ("" hides it)."""
        self.notice.setText(text)
        self.notice.setVisible(bool(text))
        self._place_notice()

    def _place_notice(self) -> None:
        if self.notice.isVisible():
            w = min(460, max(200, self.viewport().width() - 40))
            self.notice.setFixedWidth(w)
            self.notice.adjustSize()
            self.notice.move((self.width() - w) // 2, 24)
            self.notice.raise_()

    # ---- drops (the most natural place to drop a clip or a photo) ------------------------
    @staticmethod
    def _local_paths(event) -> list[str]:
        mime = event.mimeData()
        return [u.toLocalFile() for u in mime.urls() if u.isLocalFile()] if mime.hasUrls() else []

    def dragEnterEvent(self, event) -> None:  # noqa: N802
        if self._local_paths(event):
            event.setDropAction(Qt.DropAction.CopyAction)
            event.accept()
        else:
            event.ignore()

    def dragMoveEvent(self, event) -> None:  # noqa: N802 (the scene would refuse it)
        self.dragEnterEvent(event)

    def dropEvent(self, event) -> None:  # noqa: N802
        paths = self._local_paths(event)
        if paths:
            event.setDropAction(Qt.DropAction.CopyAction)
            event.accept()
            self.files_dropped.emit(paths)

    def set_overlay_visible(self, name: str, visible: bool) -> None:
        self.overlays[name].setVisible(visible)

    def set_editable(self, landmarks: bool, forehead: bool) -> None:
        self.overlays["landmarks"].editable = landmarks
        self.overlays["forehead"].editable = forehead

    def _move_divider(self, x: float) -> None:
        self._split_x = x
        self._apply_view()

    def _apply_view(self) -> None:
        h, w = self._size
        left = {"edited": 0.0, "original": float(w), "split": self._split_x}[self.view]
        self.clip.setRect(QRectF(left, 0, w - left, h))
        self.divider.setVisible(self.view == "split")

    # ---- zoom and pan ------------------------------------------------------------------
    def _scrollbars(self, on: bool) -> None:
        policy = (
            Qt.ScrollBarPolicy.ScrollBarAsNeeded if on else Qt.ScrollBarPolicy.ScrollBarAlwaysOff
        )
        self.setHorizontalScrollBarPolicy(policy)
        self.setVerticalScrollBarPolicy(policy)

    def fit(self) -> None:
        """Show the whole frame (and stay fitted when the viewer is resized)."""
        if not self.fitting:
            self.fitting = True
            self._scrollbars(False)
        h, w = self._size
        if w:
            self.fitInView(QRectF(0, 0, w, h), Qt.AspectRatioMode.KeepAspectRatio)
            self._fit_pending = False
            self._rescaled()
            self._fitted_size = (self.viewport().size(), self._size)

    def zoom(self, factor: float) -> None:
        if self.fitting:
            self.fitting = False
            self._scrollbars(True)
        self.scale(factor, factor)
        self._rescaled()

    def _rescaled(self) -> None:
        for item in self.overlays.values():
            if hasattr(item, "rescaled"):
                item.rescaled()

    def wheelEvent(self, event) -> None:  # noqa: N802
        self.zoom(1.25 if event.angleDelta().y() > 0 else 0.8)

    def showEvent(self, event) -> None:  # noqa: N802
        super().showEvent(event)
        if self._fit_pending:
            self.fit()

    def resizeEvent(self, event) -> None:  # noqa: N802
        super().resizeEvent(event)
        self._place_notice()
        # Re-fit only in fit mode and only for a size not fitted yet: never from a resize
        # the fit itself caused.
        if self.fitting and self._fitted_size != (self.viewport().size(), self._size):
            self.fit()

    def set_box_mode(self, on: bool) -> None:
        """While on, a left-button drag draws a face box (``box.drawn``)."""
        self.box.active = bool(on)
        if not on:
            self.box.start = None
        cursor = Qt.CursorShape.CrossCursor if on else Qt.CursorShape.OpenHandCursor
        self.viewport().setCursor(cursor)

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self.box.drawing:
            self.box.move(self.mapToScene(event.position().toPoint()))
            event.accept()
            return
        super().mouseMoveEvent(event)

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        if self.box.drawing and event.button() == Qt.MouseButton.LeftButton:
            self.box.release(self.mapToScene(event.position().toPoint()))
            event.accept()
            return
        super().mouseReleaseEvent(event)

    def mousePressEvent(self, event) -> None:  # noqa: N802
        if self.box.active and event.button() == Qt.MouseButton.LeftButton:
            self.box.press(self.mapToScene(event.position().toPoint()))
            event.accept()
            return
        if self.forehead_mode and event.button() == Qt.MouseButton.LeftButton:
            pos = self.mapToScene(event.position().toPoint())
            item = self.overlays["forehead"]
            # A press on an existing forehead point drags it; elsewhere places the next one.
            if item.nearest(pos.x(), pos.y(), item.scene_radius() * 3) is None:
                self.forehead_clicked.emit(pos.x(), pos.y())
                event.accept()
                return
        super().mousePressEvent(event)
