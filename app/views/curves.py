"""Per-frame curves over the whole clip: landmark speed, warp jitter, fit residual, CG
iterations. They share the time axis with the timeline; a click moves the playhead."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg

from app.project.model import Project

CURVES = (
    ("speed", "landmark speed (px/frame)", "#66bb6a"),
    ("jitter", "warp jitter (px)", "#ab47bc"),
    ("residual", "fit residual (px)", "#ffa726"),
    ("cg", "CG iterations", "#42a5f5"),
)


class ClipCurves(pg.GraphicsLayoutWidget):
    """Four small stacked plots; ``values[name]`` holds each (T,) series (NaN = unknown)."""

    def __init__(self, project: Project, parent=None) -> None:
        super().__init__(parent)
        self.project = project
        self.values: dict[str, np.ndarray] = {}
        self.items, self.lines = {}, []
        first = None
        for row, (name, label, colour) in enumerate(CURVES):
            plot = self.addPlot(row=row, col=0)
            plot.setLabel("left", label.split(" (")[0])
            plot.setMenuEnabled(False)
            plot.getAxis("left").setWidth(70)
            plot.getAxis("left").enableAutoSIPrefix(False)
            if first is None:
                first = plot
            else:
                plot.setXLink(first)
            if row < len(CURVES) - 1:
                plot.hideAxis("bottom")
            plot.setToolTip(label)
            self.items[name] = plot.plot(pen=pg.mkPen(colour, width=1.2), connect="finite")
            line = pg.InfiniteLine(angle=90, pen=pg.mkPen("#ffffff"))
            plot.addItem(line)
            self.lines.append(line)
            plot.scene().sigMouseClicked.connect(self._on_click)
        self.plots = first
        project.clip_changed.connect(self.reset)
        project.frame_changed.connect(self._on_frame)
        project.landmarks_changed.connect(lambda *_: self.update_speed())
        project.edits_changed.connect(lambda *_: self.update_speed())
        self.reset()

    def reset(self) -> None:
        n = self.project.frame_count
        self.values = {name: np.full(n, np.nan) for name, _, _ in CURVES}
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
