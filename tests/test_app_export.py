"""Editor export in the background: settings (range, quality, size) through the dialog,
remembered for the next export; progress and Cancel in the status bar while the editor
stays usable; a "finished" dialog that opens the folder."""

from __future__ import annotations

import os

from PySide6.QtCore import QObject, Slot
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import QDialogButtonBox, QMessageBox

from app.views.export_dialog import ExportProgress

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)


def _progress_widget(win):
    found = [w for w in win.statusBar().findChildren(ExportProgress) if w.isVisible()]
    return found[0] if found else None


def test_export_settings_background_and_remembered(qtbot, window, tmp_path):  # noqa: F811
    from tssw.video import open_video

    win = window
    open_sample(qtbot, win)
    p = win.project
    p.set_in_point(10)
    p.set_out_point(29)
    win.actions["export"].trigger()
    dialog = win.export_settings_dialog
    assert dialog.isVisible()
    out = tmp_path / "short.mp4"
    dialog.path.setText(str(out))
    dialog.range.setCurrentIndex(1)  # the in/out range
    dialog.crf.setValue(30)
    dialog.scale.setCurrentIndex(dialog.scale.findData(0.5))
    dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Ok).click()
    job = win.export_job
    widget = _progress_widget(win)
    assert widget is not None and widget.cancel.isEnabled()
    # The editor stays usable while it exports: a scrub shows its frame.
    shown = []
    win.session.frame_shown.connect(lambda t, *_: shown.append(t))
    p.set_frame(50)
    qtbot.waitUntil(lambda: 50 in shown, timeout=10_000)
    with qtbot.waitSignal(job.finished, timeout=120_000) as blocker:
        pass
    assert blocker.args[0], blocker.args[1]
    assert win.messages[-1][0] == "Export finished"
    assert _progress_widget(win) is None
    with open_video(out) as reader:
        assert reader.info.frame_count == 20
        assert (reader.info.width, reader.info.height) == (180, 144)
    # The next export starts from the last settings (and the folder used).
    win.actions["export"].trigger()
    again = win.export_settings_dialog
    assert again is not dialog
    assert again.crf.value() == 30 and again.scale.currentData() == 0.5
    assert again.range.currentData() is True
    assert os.path.dirname(again.path.text()) == str(tmp_path)
    again.reject()  # Cancel: nothing starts
    assert win.export_job is job


def test_cancel_export_from_the_status_bar(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.export import start_export

    win = window
    open_sample(qtbot, win)
    out = tmp_path / "cancelled.mp4"
    job = start_export(win, str(out), (0, win.project.frame_count))
    qtbot.waitUntil(lambda: "export" in _progress_widget(win).label.text(), timeout=5_000)
    with qtbot.waitSignal(job.finished, timeout=60_000) as blocker:
        _progress_widget(win).cancel.click()
    assert blocker.args == [False, "export cancelled; nothing was written"]
    assert not out.exists() and not any(tmp_path.iterdir())


class _Opened(QObject):
    def __init__(self) -> None:
        super().__init__()
        self.urls = []

    @Slot("QUrl")
    def open(self, url) -> None:
        self.urls.append(url.toLocalFile())


def test_finished_dialog_opens_the_folder(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.export import export_finished

    win = window
    win.quiet = False
    handler = _Opened()
    QDesktopServices.setUrlHandler("file", handler, "open")
    try:
        out = tmp_path / "done.mp4"
        export_finished(win, str(out), f"20 frames written to {out}")
        box = win.export_done_box
        assert isinstance(box, QMessageBox) and box.isVisible()
        (button,) = [b for b in box.buttons() if b.text() == "Open folder"]
        button.click()
        assert handler.urls == [str(tmp_path)]
    finally:
        QDesktopServices.unsetUrlHandler("file")
        win.quiet = True


def test_a_sigterm_to_the_exports_process_cancels_it_leaving_nothing(qtbot, window, tmp_path):  # noqa: F811
    # a logout signals every process of the session, the export's child among them
    import multiprocessing
    import signal
    import time

    from app.workers.export import start_export

    win = window
    open_sample(qtbot, win)
    out = tmp_path / "stopped.mp4"
    job = start_export(win, str(out), (0, win.project.frame_count))
    deadline = time.monotonic() + 60
    while not any(p.name.endswith(".part") for p in tmp_path.iterdir()):  # rendering
        assert time.monotonic() < deadline and not job.ended, "the export never started"
        qtbot.wait(5)
    (child,) = [p for p in multiprocessing.active_children() if p.name == "tssw-export"]
    with qtbot.waitSignal(job.finished, timeout=60_000) as blocker:
        os.kill(child.pid, signal.SIGTERM)
    assert blocker.args == [False, "export cancelled; nothing was written"]
    assert not any(tmp_path.iterdir())
