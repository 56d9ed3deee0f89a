"""Live plots of the current frame's warp surfaces (pyqtgraph).

Two images, the horizontal (dx) and vertical (dy) backward displacement in pixels, each
with a colour bar, and a cross-section of both along the row under the cursor (at first
the face's centre row). A 3D surface view is added when pyqtgraph's OpenGL module can be
used (it needs PyOpenGL and a GL context); otherwise a note says why and the 2D views
remain. The 3D view is to true scale: x, y and the height share one pixel scale (the
height exaggerated a fixed :data:`Z_EXAGGERATION` times, said in its title), so a 0.2 px
displacement stays flat where a 20 px one stands up; a grid of 10 px squares gives scale.
"""

from __future__ import annotations

import time

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QLabel, QTabWidget, QVBoxLayout, QWidget

_CMAP = "CET-D1"  # diverging: zero displacement is the neutral colour
Z_EXAGGERATION = 20.0  # the 3D height is the displacement times this, on the x/y scale
GRID_PX = 10  # the 3D grid's squares, frame pixels
COLOUR_PX = 2.0  # the 3D colours saturate at this displacement (fixed too, never per frame)
#: The plots take a new field at most this often, s: their repaint costs ~40 ms of GUI
#: thread (axes, colour bars, images), ~100 ms while the analysis holds the GIL (issue 10).
MIN_APPLY_INTERVAL_S = 0.25


def nice_level(v: float) -> float:
    """The colour scale's bound for a largest |displacement| ``v`` (px): ``v`` rounded up
    to 1, 2 or 5 times a power of ten (at least 0.001). The colour bars and the
    cross-section's value axis keep it until the field outgrows it or shrinks below a
    fifth of it, so their axes are not redrawn for every frame (each redraw is ~100 Python
    calls into Qt, slow while the workers hold the GIL: issue 10)."""
    v = max(float(v), 1e-3)
    exp = 10.0 ** np.floor(np.log10(v))
    for m in (1.0, 2.0, 5.0, 10.0):
        if v <= m * exp * (1 + 1e-9):
            return float(m * exp)
    return float(10 * exp)


#: The image plots' view follows the ROI when it moved by more than this, px.
ROI_SLACK_PX = 12


def surface_heights(crop: np.ndarray, roi_width: int) -> np.ndarray:
    """3D heights of a (2, h, w) displacement crop, in scene units where the ROI's width is
    2: the displacement in px on the same scale as x and y, times :data:`Z_EXAGGERATION`
    (a fixed factor, never normalised per frame)."""
    return np.asarray(crop, float) * (2.0 / max(int(roi_width), 1)) * Z_EXAGGERATION


def gl_available() -> tuple[bool, str]:
    """Whether the 3D view can be built, and why not."""
    try:
        import OpenGL  # noqa: F401
        import pyqtgraph.opengl  # noqa: F401
    except Exception as exc:  # ImportError, or a GL library failing to load
        return False, f"3D view unavailable: {exc}"
    return True, ""


class SurfacePlots(QWidget):
    """dx / dy images with colour bars and a cross-section through the cursor row."""

    def __init__(self, parent=None, allow_gl: bool = True) -> None:
        super().__init__(parent)
        self.field: np.ndarray | None = None
        self.cursor = (0, 0)
        # set_field only keeps the newest field; the plots take it in a later event-loop
        # pass (and not at all while hidden), so a burst of previews costs one update and
        # it never shares a pass with the viewer's repaint (issue 10: the GUI stall).
        self._pending = None
        self._apply_timer = QTimer(self, singleShot=True, interval=0)
        self._apply_timer.timeout.connect(self._apply)
        self._applied_at = -1e9
        self._levels = None  # each colour scale's bound now shown (nice_level)
        self._view_roi = None  # the ROI the image plots' view was set for
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.tabs = QTabWidget()
        layout.addWidget(self.tabs)

        self.graphics = pg.GraphicsLayoutWidget()
        self.tabs.addTab(self.graphics, "Surfaces")
        self.images, self.bars, self.plots = [], [], []
        for row, name in enumerate(("horizontal dx", "vertical dy")):
            plot = self.graphics.addPlot(row=row, col=0, title=f"{name} (px)")
            plot.invertY(True)
            plot.setAspectLocked(True)
            plot.hideAxis("bottom")
            image = pg.ImageItem(axisOrder="row-major")
            plot.addItem(image)
            bar = pg.ColorBarItem(values=(-1, 1), colorMap=_CMAP, interactive=False, width=12)
            bar.setImageItem(image, insert_in=plot)
            line = pg.InfiniteLine(
                angle=0, pen=pg.mkPen("#ffffff", width=1, style=Qt.PenStyle.DashLine)
            )
            plot.addItem(line)
            self.images.append(image)
            self.bars.append(bar)
            self.plots.append((plot, line))
        self.section = self.graphics.addPlot(row=2, col=0, title="cross-section at cursor row")
        self.section.setLabel("left", "px")
        self.section.addLegend(offset=(5, 5))
        self.section.setLabel("bottom", "x (px)")
        self.section.getAxis("left").enableAutoSIPrefix(False)
        self.section.enableAutoRange(x=False, y=False)  # set from the field's level
        self.curve_dx = self.section.plot(pen=pg.mkPen("#ef5350", width=1.5), name="dx")
        self.curve_dy = self.section.plot(pen=pg.mkPen("#42a5f5", width=1.5), name="dy")
        self.graphics.scene().sigMouseMoved.connect(self._on_mouse)

        self.user_cursor = False  # the user moved the cross-section (else: the face's centre)
        self.gl_view = None
        ok, why = gl_available() if allow_gl else (False, "3D view disabled")
        if ok:
            self._build_gl()
        else:
            note = QLabel(why + "\n(the 2D surfaces tab shows the same data)")
            note.setWordWrap(True)
            self.tabs.addTab(note, "3D")

    def _build_gl(self) -> None:
        import pyqtgraph.opengl as gl

        page = QWidget()
        box = QVBoxLayout(page)
        box.setContentsMargins(0, 0, 0, 0)
        self.gl_title = QLabel(
            f"Height: displacement x{Z_EXAGGERATION:g} on the x/y scale · colour "
            f"±{COLOUR_PX:g} px · grid {GRID_PX} px"
        )
        self.gl_title.setWordWrap(True)
        box.addWidget(self.gl_title)
        self.gl_view = gl.GLViewWidget()
        box.addWidget(self.gl_view, 1)
        self.gl_view.setCameraPosition(distance=4.2, elevation=32, azimuth=-70)
        self.gl_view.setBackgroundColor("k")
        # The horizontal (left) and vertical (right) surfaces side by side, in a unit box:
        # ROI width maps to 2 scene units, the larger |displacement| to 0.6.
        self.gl_surfaces = []
        for offset in (-1.15, 1.15):
            item = gl.GLSurfacePlotItem(shader=None, smooth=False, drawEdges=False)
            item.setVisible(False)  # an item without data fails to draw
            item.translate(offset, 0, 0)
            self.gl_view.addItem(item)
            self.gl_surfaces.append(item)
        self.gl_grid = gl.GLGridItem()
        self.gl_grid.setSize(4.6, 2.4)
        self.gl_grid.setSpacing(0.2, 0.2)
        self.gl_view.addItem(self.gl_grid)
        self.gl_labels = []
        for offset, text in ((-1.15, "dx"), (1.15, "dy")):
            label = gl.GLTextItem(
                pos=(offset - 0.1, 1.2, 0.0), text=text, color=(255, 255, 255, 255)
            )
            self.gl_view.addItem(label)
            self.gl_labels.append(label)
        self.tabs.addTab(page, "3D")

    # ---- data --------------------------------------------------------------------------
    def set_field(self, field: np.ndarray | None, roi=None) -> None:
        """Show a (2, H, W) float32 backward displacement (None clears the plots), in the
        next event-loop pass when visible, else once shown."""
        self._pending = (field, roi)
        if self.isVisible() and not self._apply_timer.isActive():
            self._schedule()

    def _schedule(self) -> None:
        wait = self._applied_at + MIN_APPLY_INTERVAL_S - time.perf_counter()
        self._apply_timer.start(max(0, int(1e3 * wait)))

    def flush(self) -> None:
        """Apply a field given to :meth:`set_field` now (tests, screenshots)."""
        self._apply_timer.stop()
        self._apply()

    def showEvent(self, event) -> None:  # noqa: N802 (Qt API)
        super().showEvent(event)
        if self._pending is not None and not self._apply_timer.isActive():
            self._schedule()

    def _apply(self) -> None:
        if self._pending is None:
            return
        (field, roi), self._pending = self._pending, None
        self._applied_at = time.perf_counter()
        self._show(field, roi)

    def _show(self, field: np.ndarray | None, roi=None) -> None:
        self.field = field
        if field is None:
            self._levels = self._view_roi = None
            for image in self.images:
                image.clear()
            self.curve_dx.setData([], [])
            self.curve_dy.setData([], [])
            return
        h, w = field.shape[1:]
        x0, y0, x1, y1 = roi if roi is not None else (0, 0, w, h)
        if not self.user_cursor or not (y0 <= self.cursor[1] < y1):
            self.cursor = ((x0 + x1) // 2, (y0 + y1) // 2)  # the face's centre row
        # Only the ROI can be non-zero: show it where it sits in the frame.
        crops = [comp[y0:y1, x0:x1] for comp in field]
        levels = list(self._levels) if self._levels else [None, None]
        for k, (image, bar, crop) in enumerate(zip(self.images, self.bars, crops, strict=True)):
            level = nice_level(float(np.max(np.abs(crop))) if crop.size else 0.0)
            if levels[k] is None or not (0.2 * levels[k] < level <= levels[k]):
                levels[k] = level
                bar.setLevels((-level, level))
            image.setImage(crop, autoLevels=False, levels=(-levels[k], levels[k]))
            image.setRect(x0, y0, x1 - x0, y1 - y0)
        if levels != self._levels:
            self._levels = list(levels)
            top = max(levels)
            self.section.setRange(xRange=(0, w), yRange=(-top, top), padding=0.05)
        old, new = self._view_roi, (x0, y0, x1, y1)
        if old is None or np.max(np.abs(np.subtract(old, new))) > ROI_SLACK_PX:
            self._view_roi = new
            for plot, _ in self.plots:
                plot.vb.setRange(xRange=(x0, x1), yRange=(y0, y1), padding=0.05)
        if self.gl_view is not None:
            self._set_gl(field[:, y0:y1, x0:x1])
        self._update_section()

    def _set_gl(self, crop: np.ndarray) -> None:
        """Mesh the ROI's two surfaces (decimated to ~100 vertices a side), coloured by
        value with the 2D views' colour map."""
        if crop.size == 0:
            return
        h, w = crop.shape[1:]
        step = max(1, max(h, w) // 100)
        sub = crop[:, ::step, ::step]
        v = COLOUR_PX  # a fixed colour scale, like the heights
        xs = np.linspace(-1, 1, sub.shape[2])
        ys = np.linspace(-1, 1, sub.shape[1]) * (h / max(w, 1))
        cmap = pg.colormap.get(_CMAP)
        heights = surface_heights(sub, w)
        unit = GRID_PX * 2.0 / max(w, 1)
        self.gl_grid.setSpacing(unit, unit)
        for label in self.gl_labels:
            label.setData(pos=(label.pos[0], float(ys.max()) + 0.15, 0.0))
        for item, comp, height in zip(self.gl_surfaces, sub, heights, strict=True):
            z = height.T  # GLSurfacePlotItem indexes z[x, y]
            colors = cmap.map(np.clip((comp.T / v + 1) / 2, 0, 1), mode="float")[:, ::-1]
            # image rows grow downwards: flip y so the face is upright seen from above;
            # the item wants one RGBA row per vertex, in z's (x, y) order
            item.setData(
                x=xs, y=-ys[::-1], z=np.ascontiguousarray(z[:, ::-1]),
                colors=np.ascontiguousarray(colors, np.float32).reshape(-1, 4),
            )  # fmt: skip
            item.setVisible(True)

    def set_cursor(self, x: float, y: float) -> None:
        """Move the cross-section to row ``y`` (frame pixels)."""
        self.cursor = (int(x), int(y))
        self._update_section()

    def _on_mouse(self, pos) -> None:
        for plot, _ in self.plots:
            if plot.sceneBoundingRect().contains(pos):
                p = plot.vb.mapSceneToView(pos)
                self.user_cursor = True
                self.set_cursor(p.x(), p.y())
                return

    def _update_section(self) -> None:
        if self.field is None:
            return
        h = self.field.shape[1]
        y = int(np.clip(self.cursor[1], 0, h - 1))
        for _, line in self.plots:
            line.setValue(y)
        title = f"cross-section at row {y}"
        if self.section.titleLabel.text != title:  # a new title lays the plots out again
            self.section.setTitle(title)
        x = np.arange(self.field.shape[2])
        self.curve_dx.setData(x, self.field[0, y])
        self.curve_dy.setData(x, self.field[1, y])
