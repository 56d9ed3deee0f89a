"""Editor: forehead points and landmark drags are undoable; projects save and reload;
a short range exports to a real video file."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPoint, Qt

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_open,
    wait_preview,
    window,
)


def _view_pos(win, x, y) -> QPoint:
    return win.viewer.mapFromScene(float(x), float(y))


def test_forehead_points_and_undo(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.project.set_frame(20)
    win.edit_panel.forehead.setChecked(True)
    lm = win.project.landmarks(20)
    xs = np.linspace(lm[17, 0], lm[26, 0], 7)
    y = lm[19, 1] - 30
    vp = win.viewer.viewport()
    for x in xs:
        qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=_view_pos(win, x, y))
    placed = win.project.forehead_edits[20]
    assert np.isfinite(placed).all()
    np.testing.assert_allclose(placed[:, 0], xs, atol=1.5)
    assert win.session.undo.count() == 7  # one step per placed point
    # The preview now uses the hand-placed forehead (rows 68.. of its control points).
    r = wait_preview(qtbot, win)
    # the default method moves them with the smoothed head (the hand-placed shape in face
    # coordinates is kept): within a pixel of where they were put
    np.testing.assert_allclose(r.Q[68:], placed, atol=1.0)
    win.undo()
    assert np.isnan(win.project.forehead_edits[20][6]).all()
    for _ in range(6):
        win.undo()
    assert 20 not in win.project.forehead_edits
    win.redo()
    assert np.isfinite(win.project.forehead_edits[20][0]).all()


def test_landmark_drag_is_one_undo_step(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.project.set_frame(10)
    wait_preview(qtbot, win)
    before = win.project.landmarks(10).copy()
    x, y = before[57]  # lower lip
    vp = win.viewer.viewport()
    start = _view_pos(win, x, y)
    end = _view_pos(win, x, y + 6)
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=start)
    for k in range(1, 5):  # a stroke of several moves
        mid = _view_pos(win, x, y + 1.5 * k)
        qtbot.mouseMove(vp, mid)
    qtbot.mouseMove(vp, end)
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=end)
    edited = win.project.landmarks(10)
    assert 10 in win.project.landmark_edits
    assert edited[57, 1] > before[57, 1] + 3
    np.testing.assert_array_equal(np.delete(edited, 57, 0), np.delete(before, 57, 0))
    assert win.session.undo.count() == 1
    assert 10 in win.timeline.marks(), "hand corrections are marked on the timeline"
    win.undo()
    assert 10 not in win.project.landmark_edits
    np.testing.assert_array_equal(win.project.landmarks(10), before)


def test_save_and_reload_project(qtbot, window, tmp_path):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p = win.project
    p.set_frame(33)
    win.mode_panel.buttons.button(1).click()  # beauty
    win.solver_panel.beta.setValue(5.0)
    moved = p.landmarks(33).copy()
    moved[8] += (0, 4)
    p.set_landmark_edit(33, moved)
    p.set_in_point(5)
    p.set_out_point(40)
    path = tmp_path / "session.tssw.json"
    assert win._save(str(path))
    # A fresh project state: open the clip again, then the project file.
    win.session.open(str(p.info.path), analyse=False)
    wait_open(qtbot, win)
    assert not p.landmark_edits and p.mode == "beauty"  # the mode is a setting, edits are not
    assert win.open_project(str(path)), win.messages
    wait_open(qtbot, win)
    assert p.mode == "beauty" and p.beta == 5.0 and (p.in_point, p.out_point) == (5, 40)
    np.testing.assert_allclose(p.landmarks(33), moved, atol=1e-3)
    assert p.analysed.all() and p.current_frame == 33
    assert win.session.analysis_worker is None, "no re-analysis: landmarks were saved"
    wait_preview(qtbot, win)
    # A damaged file is refused with a message; the project stays as it is.
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    assert not win.open_project(str(bad))
    assert "not a TSSW Studio project" in win.messages[-1][1]
    assert p.mode == "beauty"


def test_export_a_short_range(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.export import start_export
    from tssw.video import open_video

    win = window
    open_sample(qtbot, win)
    win.project.set_mode_param("c", 2.0, "expression")  # a strong, visible edit
    out = tmp_path / "clip_edited.mp4"
    job = start_export(win, str(out), (10, 22))
    assert job is not None, win.messages
    with qtbot.waitSignal(job.finished, timeout=60_000) as blocker:
        pass
    ok, text = blocker.args
    assert ok, text
    with open_video(str(out)) as reader:
        assert reader.info.frame_count == 12
        assert (reader.info.width, reader.info.height) == (360, 288)
        assert reader.info.has_audio
        frame = reader.frame(5)
    with open_video(str(win.project.info.path)) as src:
        original = src.frame(15)
    # The exported frame is the edited one: the mouth moved, the background did not
    # (beyond the codec's noise).
    diff = np.abs(frame.astype(int) - original.astype(int)).sum(axis=2)
    mouth = win.project.landmarks(15)[48:68]
    (x0, y0), (x1, y1) = mouth.min(0).astype(int) - 4, mouth.max(0).astype(int) + 4
    corner = diff[:60, :60].mean()
    assert diff[y0:y1, x0:x1].mean() > 2 * corner + 3, (diff[y0:y1, x0:x1].mean(), corner)
