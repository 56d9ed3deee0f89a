"""Editor: a landmark drag is carried forward through the tracker (on a worker), and one
undo restores the dragged frame and every re-tracked frame."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt

from tests.app_fixtures import (  # noqa: F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_preview,
    window,
)


def _drag(qtbot, win, x, y, dy) -> None:
    vp = win.viewer.viewport()
    pos = lambda yy: win.viewer.mapFromScene(float(x), float(yy))  # noqa: E731
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=pos(y))
    for k in range(1, 5):
        qtbot.mouseMove(vp, pos(y + dy * k / 5))
    qtbot.mouseMove(vp, pos(y + dy))
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=pos(y + dy))


def test_drag_retracks_later_frames_and_undoes_in_one_step(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p, s = win.project, win.session
    k = 10
    p.set_frame(k)
    wait_preview(qtbot, win)
    detected = p.detected.copy()
    conf = p.confidence.copy()
    before = p.landmarks(k).copy()
    x, y = before[8]  # the chin
    with qtbot.waitSignal(s.retracker.finished, timeout=60_000) as blocker:
        _drag(qtbot, win, x, y, 6.0)
    a, b = blocker.args
    qtbot.waitUntil(lambda: not s.retracker.running, timeout=10_000)
    moved = p.landmarks(k)[8, 1] - before[8, 1]
    assert 4.0 < moved < 8.0, moved
    assert a == k + 1 and b - a >= 20, (a, b)  # the sample's face is steady: a long run
    d = p.detected[a:b] - detected[a:b]
    # Later frames carry the correction: the chin sits about the drag's distance lower...
    np.testing.assert_array_less(np.abs(d[:, 8, 1] - moved), 2.5)
    # ...the rest of the face stays where the tracker had it (to a pixel or so)...
    assert np.abs(np.delete(d, 8, axis=1)).mean() < 1.0
    # ...and frames before the drag and after the re-tracked run are untouched.
    np.testing.assert_array_equal(p.detected[:a], detected[:a])
    np.testing.assert_array_equal(p.detected[b:], detected[b:])
    assert list(p.landmark_edits) == [k], "re-tracked frames are not hand corrections"
    assert s.undo.count() == 1
    wait_preview(qtbot, win)
    win.undo()
    assert k not in p.landmark_edits
    np.testing.assert_array_equal(p.detected, detected)
    np.testing.assert_array_equal(p.confidence, conf)
    win.redo()
    np.testing.assert_allclose(p.detected[a:b, 8, 1] - detected[a:b, 8, 1], d[:, 8, 1])
    assert k in p.landmark_edits


def test_retrack_after_a_newer_step_is_its_own_step_and_stops_at_a_correction(
    qtbot,
    window,  # noqa: F811
):
    from app.project import undo

    win = window
    open_sample(qtbot, win)
    p, s = win.project, win.session
    detected = p.detected.copy()
    # A hand correction on frame 30 bounds the re-track of a drag on frame 20.
    undo.copy_landmarks(s.undo, p, 30, 29)
    end = p.landmarks(20).copy()
    end[8, 1] += 5
    command = undo.move_landmark(s.undo, p, 20, p.landmarks(20), end)
    with qtbot.waitSignal(s.retracker.finished, timeout=60_000) as blocker:
        assert s.retracker.start(command)
        undo.copy_landmarks(s.undo, p, 40, 39)  # a newer step before the results arrive
    a, b = blocker.args
    qtbot.waitUntil(lambda: not s.retracker.running, timeout=10_000)
    assert (a, b) == (21, 30)
    assert s.undo.count() == 4  # copy, drag, copy, re-track
    assert 3.0 < (p.detected[21:30, 8, 1] - detected[21:30, 8, 1]).mean() < 7.0
    np.testing.assert_array_equal(p.detected[30:], detected[30:])
    win.undo()  # the re-track step alone
    np.testing.assert_array_equal(p.detected, detected)
    assert 20 in p.landmark_edits and 40 in p.landmark_edits
