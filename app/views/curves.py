"""Per-frame curves over the whole clip: landmark speed, warp jitter, fit residual, CG
iterations. A click moves the playhead.

They share the time axis with the timeline: frame ``t`` is at the same screen column in
both (the x range is fixed to the clip, ``[-0.5, T - 0.5]``, and :attr:`ClipCurves.span_changed`
tells the timeline how far the plots' data area is from this widget's left and right edges). Each plot has its title
and unit inside it (no rotated label to collide with the ticks), two ticks on its value
axis (0 and a labelled top), and a value range that never shrinks below a floor, so a 0.2 px
jitter stays a small wiggle instead of filling the plot like a 20 px one.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Signal
from PySide6.QtWidgets import QFrame

from app.project.model import Project

# (name, title, unit, colour, floor of the value axis' top)
CURVES = (
    ("speed", "landmark speed", "px/frame", "#66bb6a", 1.0),
    ("jitter", "warp jitter", "px", "#ab47bc", 0.5),
    ("residual", "fit residual", "px", "#ffa726", 0.5),
    ("cg", "CG iterations", "", "#42a5f5", 10.0),
)
AXIS_W = 46  # px, the value axis of every plot (equal, so the data areas line up)


def nice_top(values: np.ndarray, floor: float) -> float:
    """The value axis' top for ``values`` (NaN ignored): at least ``floor``, else the
    maximum rounded up to 1, 2 or 5 times a power of ten."""
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 0.0
    if top <= floor:
        return float(floor)
    exp = 10 ** np.floor(np.log10(top))
    for m in (1, 2, 5, 10):
        if top <= m * exp * (1 + 1e-9):
            return float(m * exp)
    return float(10 * exp)


class ClipCurves(pg.GraphicsLayoutWidget):
    """Four small stacked plots; ``values[name]`` holds each (T,) series (NaN = unknown).

    ``span_changed(left, right)``: the margins of the plots' data area from this widget's
    left and right edges, px (the timeline lays its frames out with the same margins).
    """

    span_changed = Signal(float, float)

    def __init__(self, project: Project, parent=None) -> None:
        super().__init__(parent)
        self.project = project
        self.values: dict[str, np.ndarray] = {}
        self.items, self.lines, self.plot_items, self.tops = {}, [], {}, {}
        self.ci.layout.setContentsMargins(2, 2, 6, 2)
        self.ci.layout.setVerticalSpacing(1)
        self.setFrameShape(QFrame.Shape.NoFrame)
        first = None
        for row, (name, title, unit, colour, _) in enumerate(CURVES):
            plot = self.addPlot(row=row, col=0)
            plot.setMenuEnabled(False)
            plot.setMouseEnabled(x=False, y=False)
            # Ranges are set here, never by pyqtgraph's auto-range: x is the clip (linked
            # plots would otherwise pull each other off the timeline's axis), y the floor.
            plot.enableAutoRange(x=False, y=False)
            plot.hideButtons()
            left = plot.getAxis("left")
            left.setWidth(AXIS_W)
            left.enableAutoSIPrefix(False)
            if first is None:
                first = plot
            else:
                plot.setXLink(first)
            if row < len(CURVES) - 1:
                plot.hideAxis("bottom")
            else:
                plot.getAxis("bottom").setHeight(22)
            label = f"{title} ({unit})" if unit else title
            plot.setToolTip(label)
            text = pg.TextItem(label, color=colour, anchor=(0, 0), fill=(0, 0, 0, 170))
            text.setParentItem(plot.vb)  # fixed in the plot's corner, not in data space
            text.setPos(6, 0)
            self.items[name] = plot.plot(pen=pg.mkPen(colour, width=1.2), connect="finite")
            line = pg.InfiniteLine(angle=90, pen=pg.mkPen("#ffffff"))
            plot.addItem(line)
            self.lines.append(line)
            self.plot_items[name] = plot
            plot.scene().sigMouseClicked.connect(self._on_click)
        self.plots = first
        first.vb.sigResized.connect(self._emit_span)
        project.clip_changed.connect(self.reset)
        project.frame_changed.connect(self._on_frame)
        project.landmarks_changed.connect(lambda *_: self.update_speed())
        project.edits_changed.connect(lambda *_: self.update_speed())
        self.reset()

    # ---- the shared time axis ----------------------------------------------------------
    def span(self) -> tuple[float, float]:
        """Left and right edges of the data area, in this widget's pixels."""
        rect = self.plots.vb.sceneBoundingRect()
        left = self.mapFromScene(rect.topLeft()).x()
        right = self.mapFromScene(rect.topRight()).x()
        return float(left), float(right)

    def x_of(self, t: float) -> float:
        """The widget pixel column of frame ``t`` (the playhead's)."""
        p = self.plots.vb.mapViewToScene(pg.Point(t, 0))
        return float(self.mapFromScene(p).x())

    def _emit_span(self, *_) -> None:
        if getattr(self, "plots", None) is None:
            return  # pyqtgraph's constructor resizes before the plots exist
        left, right = self.span()
        self.span_changed.emit(left, self.width() - right)

    def resizeEvent(self, event) -> None:  # noqa: N802 (Qt API)
        super().resizeEvent(event)
        self._emit_span()

    # ---- data --------------------------------------------------------------------------
    def reset(self) -> None:
        n = self.project.frame_count
        self.values = {name: np.full(n, np.nan) for name, *_ in CURVES}
        self.plots.setXRange(-0.5, max(n, 1) - 0.5, padding=0)
        # Frame numbers are whole: ticks every 1, 2 or 5 times a power of ten frames.
        major = max(1.0, nice_top(np.array([n / 8.0]), 1.0))
        bottom = self.plot_items[CURVES[-1][0]].getAxis("bottom")
        bottom.setTickSpacing(levels=[(major, 0.0)])
        for name in self.items:
            self._redraw(name)

    def update_speed(self) -> None:
        self.values["speed"] = self.project.landmark_speed()
        self._redraw("speed")

    def clear_warp(self) -> None:
        for name in ("jitter", "residual", "cg"):
            self.values[name][:] = np.nan
            self._redraw(name)

    def set_warp_values(self, t: int, cg: int, residual: float, jitter: float) -> None:
        if t < len(self.values["cg"]):
            self.values["cg"][t] = cg
            self.values["residual"][t] = residual
            self.values["jitter"][t] = jitter

    def redraw_warp(self) -> None:
        for name in ("jitter", "residual", "cg"):
            self._redraw(name)

    def _redraw(self, name: str) -> None:
        y = self.values.get(name, np.zeros(0))
        self.items[name].setData(np.arange(len(y)), y)
        floor = next(c[4] for c in CURVES if c[0] == name)
        top = nice_top(np.asarray(y, float), floor)
        if self.tops.get(name) == top:
            return  # the same axis: redrawing it is ~100 Python calls into Qt (issue 10)
        self.tops[name] = top
        plot = self.plot_items[name]
        # The top is labelled a little below the plot's edge; 0 (the bottom) is a tick
        # without text, so stacked plots' labels never run into each other.
        plot.setYRange(0, top / 0.8, padding=0)
        plot.getAxis("left").setTicks([[(0.0, ""), (top, f"{top:g}")], []])

    def _on_frame(self, t: int) -> None:
        for line in self.lines:
            line.setValue(t)

    def _on_click(self, event) -> None:
        for item in self.items.values():
            vb = item.getViewBox()
            if vb.sceneBoundingRect().contains(event.scenePos()):
                self.project.set_frame(int(round(vb.mapSceneToView(event.scenePos()).x())))
                return

    def high_jitter_frames(self, factor: float = 3.0) -> np.ndarray:
        """Frames whose jitter exceeds ``factor`` times the clip's median jitter."""
        j = self.values.get("jitter")
        if j is None or not np.isfinite(j).any():
            return np.zeros(0, int)
        med = np.nanmedian(j)
        return np.flatnonzero(np.nan_to_num(j, nan=0.0) > factor * max(med, 1e-3))
