"""Editor: open the sample by a drop, scrub, keys, bad drops leave the project untouched."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPoint, Qt

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    drop_file,
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_open,
    wait_preview,
    window,
)


def test_drop_opens_sample_and_scrubbing_shows_frames(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p = win.project
    assert p.info.frame_count == 75 and (p.info.width, p.info.height) == (360, 288)
    # The sample has a face in every frame: real dlib landmarks, confidences in (0, 1].
    assert np.isfinite(p.detected).all()
    assert (p.confidence > 0).all()
    assert win.timeline.thumbnails, "the analysis gives the timeline thumbnails"
    # Scrub with the mouse on the timeline: the frame under the cursor is shown.
    tl = win.timeline
    x = int(tl.width() * 0.75)
    qtbot.mouseClick(tl, Qt.MouseButton.LeftButton, pos=QPoint(x, tl.height() // 2))
    want = tl.frame_at(x)
    assert p.current_frame == want and want > 40
    first = wait_preview(qtbot, win)
    # A different frame gives a different picture (the clip moves).
    win.first_frame()
    assert p.current_frame == 0
    result0 = wait_preview(qtbot, win)
    assert not np.array_equal(first.edited, result0.edited)
    # Keys: Right / Shift+Right / End / Home.
    win.activateWindow()
    qtbot.keyClick(win, Qt.Key.Key_Right)
    assert p.current_frame == 1
    qtbot.keyClick(win, Qt.Key.Key_Right, Qt.KeyboardModifier.ShiftModifier)
    assert p.current_frame == 26  # one second at 25 fps
    qtbot.keyClick(win, Qt.Key.Key_End)
    assert p.current_frame == 74
    qtbot.keyClick(win, Qt.Key.Key_I)  # in point can't exceed out point: clamps
    qtbot.keyClick(win, Qt.Key.Key_Home)
    qtbot.keyClick(win, Qt.Key.Key_O)
    assert (p.in_point, p.out_point) == (0, 0) or p.in_point <= p.out_point
    assert win.session.last_latency_ms["frame"] > 0


def test_bad_drops_leave_the_project_untouched(qtbot, window, tmp_path):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    before = (win.project.info, win.project.detected.copy())
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video")
    drop_file(qtbot, win, text)
    assert win.session.opening, "the file is opened on a worker, not on the GUI thread"
    assert win.project.info == before[0], "the project is untouched while it opens"
    wait_open(qtbot, win)
    photo = tmp_path / "face.png"
    import cv2

    cv2.imwrite(str(photo), np.zeros((32, 32, 3), np.uint8))
    drop_file(qtbot, win, photo)  # a photo outside makeup mode
    assert len(win.messages) == 2, win.messages
    assert "notes.mp4" in win.messages[0][1] or "video" in win.messages[0][1].lower()
    assert "makeup" in win.messages[1][1]
    assert win.project.info == before[0]
    np.testing.assert_array_equal(win.project.detected, before[1])


def test_playback_plays_at_the_clip_rate(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.first_frame()
    win.toggle_play()
    qtbot.wait(1200)
    win.toggle_play()
    # Real time: about 25 frames per second, whatever the preview managed to show.
    assert 20 <= win.project.current_frame <= 40, win.project.current_frame
    assert win.playback.achieved_fps > 0
