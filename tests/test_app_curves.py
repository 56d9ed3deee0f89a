"""The curves under the timeline and the surface plots are legible and to scale: one time
axis with the timeline (same screen column for a frame in both), titles with units that do
not collide with the tick labels, value axes that do not blow a 0.2 px wiggle up to fill
the plot, a 3D height on the x/y pixel scale, a cross-section on the face's centre row."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPoint, QPointF, QRectF

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: F401
    SAMPLE,
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)


def test_curves_share_the_timeline_axis_and_have_clear_labels(qtbot, window):  # noqa: F811
    win = window
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    p, tl, curves = win.project, win.timeline, win.curves
    n = p.frame_count
    for name in curves.values:  # data in every plot: no auto-range moves the time axis
        curves.values[name] = np.linspace(0.0, 3.0, n)
        curves._redraw(name)
    for plot in curves.plot_items.values():
        assert plot.vb.viewRange()[0] == [-0.5, n - 0.5]
    for size in ((1400, 900), (1100, 760)):
        win.resize(*size)
        qtbot.wait(50)

        def aligned(size=size):
            for t in (0, n // 2, n - 1):
                a = tl.mapToGlobal(QPoint(int(round(tl._x(t))), 0)).x()
                b = curves.mapToGlobal(QPoint(int(round(curves.x_of(t))), 0)).x()
                assert abs(a - b) <= 1, (size, t, a, b)

        qtbot.waitUntil(aligned, timeout=3000)
        assert tl.frame_at(tl._x(n // 2)) == n // 2
    # A playhead line drawn by the curves sits at the timeline's playhead.
    p.set_frame(n // 3)
    line = curves.lines[0]
    x_line = curves.mapFromScene(line.mapToScene(QPointF(0, 0))).x()
    assert abs(x_line - tl._x(n // 3)) <= 1.5
    # Titles inside the plots, clear of the value axis and its tick labels.
    for name, plot in curves.plot_items.items():
        left = plot.getAxis("left")
        assert not left.label.isVisible() or not left.labelText, name
        title = [c for c in plot.vb.childItems() if c.__class__.__name__ == "TextItem"][0]
        assert "(" in title.textItem.toPlainText() or name == "cg"
        axis = left.mapRectToScene(QRectF(0, 0, left.width(), left.height()))
        assert title.sceneBoundingRect().left() >= axis.right() + 2, name


def test_value_axes_keep_small_wiggles_small(qtbot, window):  # noqa: F811
    curves = window.curves
    curves.values["jitter"] = np.full(50, 0.2)
    curves.values["jitter"][::2] = 0.0
    curves._redraw("jitter")
    assert curves.tops["jitter"] == 0.5  # the floor: 0.2 px fills 2/5 of the value axis
    low = curves.plot_items["jitter"].vb.viewRange()[1]
    curves.values["jitter"] = np.linspace(0, 17.0, 50)
    curves._redraw("jitter")
    assert curves.tops["jitter"] == 20.0
    high = curves.plot_items["jitter"].vb.viewRange()[1]
    assert high[1] / low[1] > 15
    ticks = curves.plot_items["jitter"].getAxis("left")._tickLevels[0]
    assert ticks == [(0.0, ""), (20.0, "20")]


def test_3d_heights_are_to_scale_and_the_section_starts_on_the_face(qtbot):
    from app.views.surfaces import Z_EXAGGERATION, SurfacePlots, surface_heights

    small, big = np.full((2, 4, 4), 0.2), np.full((2, 4, 4), 20.0)
    hs, hb = surface_heights(small, 200), surface_heights(big, 200)
    assert np.allclose(hb / hs, 100.0)  # never normalised per frame
    assert np.allclose(hb, 20.0 * 2 / 200 * Z_EXAGGERATION)  # the x/y scale: width 200 -> 2
    plots = SurfacePlots(allow_gl=False)
    qtbot.addWidget(plots)
    field = np.zeros((2, 120, 160), np.float32)
    field[0, 60, 40:120] = np.linspace(0, 3, 80)
    plots.set_field(field, (40, 30, 120, 90))
    assert plots.field is None  # hidden: applied once shown (or flushed)
    plots.set_field(np.zeros_like(field), None)
    plots.set_field(field, (40, 30, 120, 90))  # a burst: only the newest is applied
    plots.flush()
    assert plots.field is field
    assert plots.cursor[1] == 60  # the ROI's centre row, not row 0
    x, y = plots.curve_dx.getData()
    assert np.isclose(np.max(y), 3.0)
    assert plots.section.titleLabel.text == "cross-section at row 60"


def test_surface_colour_scales_change_only_when_the_field_outgrows_them(qtbot):
    """Issue 10: each new colour scale or view range redraws an axis (~100 Python calls
    into Qt, slow while the workers hold the GIL); the scale is a nice number kept while
    the field stays within a fifth of it and it, the view kept until the ROI moves."""
    from app.views.surfaces import ROI_SLACK_PX, SurfacePlots, nice_level

    assert [nice_level(v) for v in (0.0, 0.07, 0.1, 0.11, 0.3, 1.7, 4.2, 7.0)] == [
        0.001, 0.1, 0.1, 0.2, 0.5, 2.0, 5.0, 10.0,
    ]  # fmt: skip
    plots = SurfacePlots(allow_gl=False)
    qtbot.addWidget(plots)
    field = np.zeros((2, 120, 160), np.float32)
    field[0, 60, 40:120] = np.linspace(0, 1.7, 80)
    field[1, 50, 40:120] = -0.3
    plots._show(field, (40, 30, 120, 90))
    assert [b.levels() for b in plots.bars] == [(-2.0, 2.0), (-0.5, 0.5)]
    view = plots.plots[0][0].vb.viewRange()
    plots._show(field * 0.9, (40 + ROI_SLACK_PX, 30, 120, 90))  # a little smaller, moved
    assert [b.levels() for b in plots.bars] == [(-2.0, 2.0), (-0.5, 0.5)]
    assert plots.plots[0][0].vb.viewRange() == view
    assert plots.images[0].levels is not None and tuple(plots.images[0].levels) == (-2.0, 2.0)
    plots._show(field * 3.0, (40 + ROI_SLACK_PX + 1, 30, 120, 90))  # outgrown, moved further
    assert [b.levels() for b in plots.bars] == [(-10.0, 10.0), (-1.0, 1.0)]
    assert plots.plots[0][0].vb.viewRange() != view
    plots._show(field * 0.1, (40, 30, 120, 90))  # far smaller: a finer scale again
    assert [b.levels() for b in plots.bars] == [(-0.2, 0.2), (-0.05, 0.05)]
    assert np.allclose(plots.section.vb.viewRange()[1], np.array([-0.2, 0.2]) * 1.1, atol=0.01)
