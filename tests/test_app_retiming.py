"""Editor: the retiming plot (replacement's time warp) and the fold guard's note."""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from tests._faces import mean_face, open_mouth, place
from tests._render_data import SAMPLE

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_preview,
    window,
)


def _replacement_mode():
    """A real replacement mode prepared on a source saying the target's words half as fast
    (generated faces; the source file is only checked to exist, prepare reads no frame)."""
    from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
    from tssw.modes import Clip
    from tssw.modes.replacement import ReplacementMode, ReplacementParams

    def talking(openings, scale, centre):
        return np.array([place(open_mouth(mean_face(), a), scale, 0, centre) for a in openings])

    target = talking(0.3 * np.abs(np.sin(np.linspace(0, 4 * np.pi, 60))), 80, (180, 150))
    source = talking(0.3 * np.abs(np.sin(np.linspace(0, 4 * np.pi, 120))), 90, (200, 160))
    target[10:14] = np.nan  # the face lost for a moment: not on the path
    video = VideoIdentity("source.mpg", 360, 288, len(source), Fraction(25))
    mode = ReplacementMode(ReplacementParams(source=SAMPLE))
    mode.attach_landmarks(SAMPLE, LandmarkSequence(video=video, points=source))
    mode.prepare(Clip(points=target, forehead=None, size=(288, 360)))
    return mode


def test_the_panel_plots_the_time_warp_path_and_its_offsets(qtbot):
    from app.panels.retiming import RetimingPanel
    from app.workers.engine import mode_report

    mode = _replacement_mode()
    panel = RetimingPanel()
    qtbot.addWidget(panel)
    panel.show()
    rep = mode_report(mode)
    panel.set_report(rep)
    assert panel.plot.isVisible() and panel.retime_label.isVisible()
    x, y = panel.path_data()
    ok = np.flatnonzero(mode.ok)
    assert 10 not in x and len(x) == len(ok)
    np.testing.assert_array_equal(x, ok)
    np.testing.assert_array_equal(y, mode.map[ok])
    # Half as fast: the source runs ahead, about twice the target's frame number.
    assert np.all(np.diff(y) >= 0) and 1.5 < y[-1] / x[-1] < 2.5
    off = mode.map[ok] - ok
    text = panel.retime_label.text()
    assert f"{off.mean():+.1f}" in text and f"{off.min():+d} .. {off.max():+d}" in text
    # The dashed line: the identity shifted by the mean offset.
    lx, ly = panel.mean_line.getData()
    np.testing.assert_allclose(ly - lx, off.mean())
    assert panel.guard_label.text().startswith("fold guard: ")
    # Another mode's report: no path, only the guard's note; nothing at all: hidden.
    panel.set_report({"guard_note": "2 of 9 frames limited to keep the warp from folding"})
    assert not panel.plot.isVisible() and panel.guard_label.isVisible()
    assert "2 of 9 frames" in panel.guard_label.text()
    panel.set_report(None)
    assert not panel.isVisible()


def test_the_window_shows_the_guard_note_after_a_preview(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.project.set_mode_param("c", 3.0, "expression")  # strong: the guard may act
    win.project.set_frame(30)
    result = wait_preview(qtbot, win, timeout=30_000)
    assert result.report is not None and result.report.get("guard_note")
    qtbot.waitUntil(lambda: win.retiming.guard_label.isVisible(), timeout=5_000)
    assert win.retiming.guard_label.text() == f"fold guard: {result.report['guard_note']}"
    assert not win.retiming.plot.isVisible()  # expression has no source to retime
