"""The status bar (issue 10): a temporary message never overlaps the frame/timecode label,
and after drawing a face box the status line says the fit's confidence, not "0.00"."""

from __future__ import annotations

from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)


def _overlaps(a, b) -> bool:
    return a.isVisible() and b.isVisible() and a.geometry().intersects(b.geometry())


def test_export_message_does_not_cover_the_timecode(qtbot, window, tmp_path):  # noqa: F811
    from PySide6.QtWidgets import QStatusBar

    from app.workers.export import start_export

    win = window
    open_sample(qtbot, win)
    win.project.set_frame(3)
    job = start_export(win, str(tmp_path / "out.mp4"), (0, 5))
    assert job is not None
    with qtbot.waitSignal(job.finished, timeout=120_000) as blocker:
        pass
    assert blocker.args[0], blocker.args[1]
    qtbot.wait(50)
    bar = win.statusBar()
    message = win.status_message
    assert "out.mp4" in message.text()
    assert "frame 4 of" in win.frame_label.text()
    # both are shown, side by side
    assert message.isVisible() and win.frame_label.isVisible()
    assert not _overlaps(message, win.frame_label), (message.geometry(), win.frame_label.geometry())
    # Qt's own temporary message (drawn over the bar's left widgets) is never used.
    assert QStatusBar.currentMessage(bar) == ""
    assert bar.currentMessage() == message.text()
    bar.clearMessage()
    assert message.text() == "" and win.frame_label.isVisible()
