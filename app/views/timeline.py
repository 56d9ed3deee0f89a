"""The timeline: thumbnails, playhead, in/out range, marks and keyframes (diamonds); click or
drag to scrub; drag a keyframe's diamond to move the key (one undo step).

Under the thumbnails, the cache bar (as in Resolve) shows the frames the render cache holds
edited for the current parameters: playback shows those edited at the clip's rate.

Marks (one colour each): no face, low landmark confidence, hand corrections, high jitter.
The widget paints from the project model and a dict of thumbnails; it holds no frames.
Frames are laid out between a left and a right margin (:meth:`Timeline.set_margins`), so that
frame ``t`` sits at the same screen column as in the curves below (one time axis).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPen, QPixmap, QPolygonF, QUndoStack
from PySide6.QtWidgets import QSizePolicy, QWidget

from app.project import undo_params
from app.project.model import Project

MARK_COLOURS = {
    "no_face": QColor("#ef5350"),
    "low_confidence": QColor("#ffa726"),
    "corrected": QColor("#26c6da"),
    "jitter": QColor("#ab47bc"),
}
THUMB_H = 44
MARK_H = 10
RULER_H = 14
CACHE_H = 3
CACHE_COLOUR = QColor("#42a5f5")
KEY_COLOUR = QColor("#ffd54f")
KEY_R = 6  # half-size of a key's diamond, px


class Timeline(QWidget):
    """Scrub bar over the whole clip. ``marks()`` lists every marked frame, sorted."""

    def __init__(self, project: Project, stack: QUndoStack | None = None, parent=None) -> None:
        super().__init__(parent)
        self.project, self.stack = project, stack
        self._key_drag: tuple[int, int] | None = None  # (key frame, frame it is dragged to)
        self.margins = (0.0, 0.0)  # px left and right of the frames (the curves' axis)
        self.thumbnails: dict[int, QPixmap] = {}
        self._strip, self._strip_key = None, None  # the thumbnails drawn as one pixmap
        self.jitter_frames = np.zeros(0, int)
        self.cache_source = None  # callable(n) -> (n,) bool of rendered frames
        self.setMinimumHeight(RULER_H + THUMB_H + CACHE_H + MARK_H + 4)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setMouseTracking(False)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        project.clip_changed.connect(self._on_clip)
        for sig in (
            project.frame_changed,
            project.landmarks_changed,
            project.edits_changed,
            project.range_changed,
            project.keyframes_changed,
            project.mode_changed,
        ):
            sig.connect(self.update)

    def sizeHint(self) -> QSize:  # noqa: N802 (Qt API)
        return QSize(800, RULER_H + THUMB_H + CACHE_H + MARK_H + 4)

    def _on_clip(self) -> None:
        self.thumbnails.clear()
        self._strip_key = None
        self.jitter_frames = np.zeros(0, int)
        self.update()

    def add_thumbnail(self, t: int, thumb: np.ndarray) -> None:
        """Add a small (h, w, 3) uint8 BGR thumbnail of frame ``t``."""
        thumb = np.ascontiguousarray(thumb)
        h, w = thumb.shape[:2]
        image = QImage(thumb.data, w, h, 3 * w, QImage.Format.Format_BGR888).copy()
        self.thumbnails[t] = QPixmap.fromImage(image)
        self._strip_key = None
        self.update()

    def set_cache_source(self, source) -> None:
        """``source(n)`` returns the (n,) bool mask of frames cached edited."""
        self.cache_source = source
        self.update()

    def cached_frames(self) -> np.ndarray:
        n = self.project.frame_count
        if self.cache_source is None or n == 0:
            return np.zeros(n, bool)
        return np.asarray(self.cache_source(n), bool)

    def set_jitter_frames(self, frames: np.ndarray) -> None:
        self.jitter_frames = np.asarray(frames, int)
        self.update()

    # ---- marks -------------------------------------------------------------------------
    def mark_sets(self) -> dict[str, np.ndarray]:
        p = self.project
        return {
            "no_face": p.no_face_frames(),
            "low_confidence": p.low_confidence_frames(),
            "corrected": p.corrected_frames(),
            "jitter": self.jitter_frames,
        }

    def marks(self) -> np.ndarray:
        sets = [a for a in self.mark_sets().values() if len(a)]
        return np.unique(np.concatenate(sets)) if sets else np.zeros(0, int)

    # ---- geometry ----------------------------------------------------------------------
    def set_margins(self, left: float, right: float) -> None:
        """Lay frames out ``left`` px from the left edge to ``right`` px from the right one
        (the curves' data area, in a widget as wide as this one and aligned with it)."""
        margins = (max(0.0, float(left)), max(0.0, float(right)))
        if margins != self.margins:
            self.margins = margins
            self.update()

    def _span(self) -> tuple[float, float]:
        """The first column and the width of the frames' area."""
        left, right = self.margins
        return left, max(self.width() - left - right, 1.0)

    def _x(self, t: float) -> float:
        n = max(self.project.frame_count, 1)
        x0, w = self._span()
        return x0 + (t + 0.5) * w / n

    def frame_at(self, x: float) -> int:
        n = max(self.project.frame_count, 1)
        x0, w = self._span()
        return int(np.clip(np.floor((x - x0) / w * n), 0, n - 1))

    def key_at(self, x: float, y: float) -> int | None:
        """The key frame whose diamond is under ``(x, y)`` (widget pixels), or None."""
        if abs(y - (RULER_H + THUMB_H / 2)) > KEY_R + 2:
            return None
        keys = [t for t in self.key_frames() if abs(self._x(t) - x) <= KEY_R + 2]
        return min(keys, key=lambda t: abs(self._x(t) - x)) if keys else None

    def mousePressEvent(self, event) -> None:  # noqa: N802
        pos = event.position()
        t = self.key_at(pos.x(), pos.y()) if self.stack is not None else None
        if t is not None and event.button() == Qt.MouseButton.LeftButton:
            self._key_drag = (t, t)
            self.project.set_frame(t)
            return
        self.project.set_frame(self.frame_at(pos.x()))

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if not event.buttons() & Qt.MouseButton.LeftButton:
            return
        if self._key_drag is not None:
            self._key_drag = (self._key_drag[0], self.frame_at(event.position().x()))
            self.update()
            return
        self.project.set_frame(self.frame_at(event.position().x()))

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        if self._key_drag is None:
            return
        (t, to), self._key_drag = self._key_drag, None
        p = self.project
        moved = False
        for (mode, param), keyed in list(p.keyframes.items()):
            if mode == p.mode and t in keyed:
                moved |= undo_params.move_key(self.stack, p, mode, param, t, to)
        if moved:
            p.set_frame(to)
        self.update()

    # ---- painting ----------------------------------------------------------------------
    def paintEvent(self, event) -> None:  # noqa: N802
        p = self.project
        painter = QPainter(self)
        w, n = self.width(), p.frame_count
        painter.fillRect(self.rect(), QColor("#2b2d30"))
        if n == 0:
            painter.setPen(QColor("#aaaaaa"))
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, "drop a video here")
            return
        self._paint_ruler(painter, w, n)
        self._paint_thumbnails(painter, w, n)
        # In/out range: dim what is outside it.
        x_in, x_out = self._x(p.in_point - 0.5), self._x(p.out_point + 0.5)
        shade = QColor(0, 0, 0, 140)
        x0, span = self._span()
        painter.fillRect(QRectF(x0, RULER_H, x_in - x0, THUMB_H), shade)
        painter.fillRect(QRectF(x_out, RULER_H, x0 + span - x_out, THUMB_H), shade)
        painter.setPen(QPen(QColor("#ffeb3b"), 2))
        painter.drawLine(int(x_in), RULER_H, int(x_in), RULER_H + THUMB_H)
        painter.drawLine(int(x_out), RULER_H, int(x_out), RULER_H + THUMB_H)
        # The cache bar: frames rendered edited for the current parameters.
        painter.setPen(Qt.PenStyle.NoPen)
        for a, b in _runs(self.cached_frames()):
            x0, x1 = self._x(a - 0.5), self._x(b - 0.5)
            painter.fillRect(QRectF(x0, RULER_H + THUMB_H, x1 - x0, CACHE_H), CACHE_COLOUR)
        # Analysis progress: a thin bar under the thumbnails where landmarks exist.
        y_marks = RULER_H + THUMB_H + CACHE_H + 2
        done = p.analysed
        for a, b in _runs(done):
            x0, x1 = self._x(a - 0.5), self._x(b - 0.5)
            painter.fillRect(QRectF(x0, y_marks - 2, x1 - x0, 2), QColor("#66bb6a"))
        cell = max(w / n, 2.0)
        x0, span = self._span()
        for name, frames in self.mark_sets().items():
            if not len(frames):
                continue
            painter.setBrush(MARK_COLOURS[name])
            row = list(MARK_COLOURS).index(name)
            # One call for all of a kind's marks (a call per frame was hundreds of calls
            # into Qt, each waiting for the GIL while the workers run: issue 10).
            xs = x0 + (np.asarray(frames, float) + 0.5) * span / n - cell / 2
            y = y_marks + row * 2
            painter.drawRects([QRectF(x, y, cell, 2.5) for x in xs.tolist()])
        self._paint_keys(painter)
        # Playhead.
        x = self._x(p.current_frame)
        painter.setPen(QPen(QColor("#ffffff"), 2))
        painter.drawLine(int(x), 0, int(x), self.height())

    def key_frames(self) -> list[int]:
        """Frames with a key of the current mode's parameters (drawn as diamonds)."""
        p = self.project
        return sorted({t for (m, _), keyed in p.keyframes.items() if m == p.mode for t in keyed})

    def _paint_keys(self, painter: QPainter) -> None:
        painter.setPen(QPen(QColor("#212121"), 1))
        painter.setBrush(KEY_COLOUR)
        y = RULER_H + THUMB_H / 2
        frames = self.key_frames()
        if self._key_drag is not None:  # the dragged key is drawn where it would land
            t0, to = self._key_drag
            frames = [to if t == t0 else t for t in frames]
        r = KEY_R
        for t in frames:
            x = self._x(t)
            painter.drawPolygon(QPolygonF([QPointF(x, y - r), QPointF(x + r, y),
                                           QPointF(x, y + r), QPointF(x - r, y)]))  # fmt: skip

    def _paint_ruler(self, painter: QPainter, w: int, n: int) -> None:
        painter.setPen(QColor("#9e9e9e"))
        fps = float(self.project.info.fps) if self.project.info else 25.0
        # A tick every second, labelled every few seconds so labels never collide.
        seconds = n / fps
        step = max(1, int(np.ceil(seconds / max(self._span()[1] / 60, 1))))
        for s in range(0, int(seconds) + 1, step):
            x = self._x(s * fps - 0.5)
            painter.drawLine(int(x), RULER_H - 4, int(x), RULER_H)
            painter.drawText(int(x) + 2, RULER_H - 3, f"{s}s")

    def _paint_thumbnails(self, painter: QPainter, w: int, n: int) -> None:
        if not self.thumbnails:
            return
        x0, span = self._span()
        key = (len(self.thumbnails), x0, span, n, self.devicePixelRatioF())
        if self._strip_key != key:  # drawn again only when it changed, not at each repaint
            self._strip_key, self._strip = key, self._thumbnail_strip(x0, span)
        painter.drawPixmap(QPointF(x0, RULER_H), self._strip)

    def _thumbnail_strip(self, x0: float, span: float) -> QPixmap:
        """The thumbnails laid out over ``span`` px, THUMB_H high, as one pixmap."""
        ratio = self.devicePixelRatioF()
        strip = QPixmap(max(1, int(np.ceil(span * ratio))), int(np.ceil(THUMB_H * ratio)))
        strip.setDevicePixelRatio(ratio)
        strip.fill(QColor("#2b2d30"))
        keys = np.array(sorted(self.thumbnails))
        any_thumb = self.thumbnails[int(keys[0])]
        tw = THUMB_H * any_thumb.width() / max(any_thumb.height(), 1)
        painter = QPainter(strip)
        for i in range(int(np.ceil(span / tw))):
            # The thumbnail nearest the slot's centre frame (they arrive as analysis runs).
            t = self.frame_at(x0 + (i + 0.5) * tw)
            k = int(keys[np.argmin(np.abs(keys - t))])
            painter.drawPixmap(
                QRectF(i * tw, 0, tw, THUMB_H),
                self.thumbnails[k],
                QRectF(self.thumbnails[k].rect()),
            )
        painter.end()
        return strip


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open runs ``[a, b)`` of True in a 1-D bool array."""
    padded = np.concatenate([[False], mask, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
