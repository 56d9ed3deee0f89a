"""Editor: drops on the viewer (copy, never move), and a mode lacking its input shows the
unedited frame with a notice saying what to give, never the previous mode's edit."""

from __future__ import annotations

import shutil

import numpy as np
from PySide6.QtCore import QMimeData, QPoint, Qt, QUrl
from PySide6.QtGui import QDragEnterEvent, QDropEvent
from PySide6.QtWidgets import QApplication, QMessageBox

from app.project.model import MODES
from tests.app_fixtures import SAMPLE, as_user, no_dangling_threads  # noqa: F401


def drop_on(widget, path):
    """A real drag enter + drop on ``widget`` offering Copy and Move; returns the drop."""
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    pos = QPoint(widget.width() // 2, widget.height() // 2).toPointF()
    actions = Qt.DropAction.CopyAction | Qt.DropAction.MoveAction
    enter = QDragEnterEvent(pos, actions, mime, Qt.MouseButton.LeftButton,
                            Qt.KeyboardModifier.NoModifier)  # fmt: skip
    QApplication.sendEvent(widget, enter)
    assert enter.isAccepted(), "the viewer refused the drag"
    assert enter.dropAction() == Qt.DropAction.CopyAction
    drop = QDropEvent(pos, actions, mime, Qt.MouseButton.LeftButton,
                      Qt.KeyboardModifier.NoModifier)  # fmt: skip
    QApplication.sendEvent(widget, drop)
    assert drop.isAccepted() and drop.dropAction() == Qt.DropAction.CopyAction
    return drop


def _images_equal(a, b) -> bool:
    return a.pixmap().toImage() == b.pixmap().toImage()


def test_missing_template_and_source_and_drops_on_the_viewer(qtbot, tmp_path, as_user):  # noqa: F811
    import cv2

    start, answers = as_user
    win = start([])
    s, p, v = win.session, win.project, win.viewer
    qtbot.waitUntil(lambda: p.info is not None and p.analysed.all() and s.analysis_worker is None,
                    timeout=60_000)  # fmt: skip
    p.set_frame(40)

    def edited():
        r = s.result
        assert r is not None and r.t == 40 and r.P is not None, (r, answers.asked)
        assert not _images_equal(v.base, v.top), (s.original_t, v.view)

    qtbot.waitUntil(edited, timeout=30_000)
    # Makeup with no template: the unedited frame, and a notice over it.
    win.mode_panel.buttons.button(MODES.index("makeup")).click()
    qtbot.waitUntil(lambda: v.notice.isVisible(), timeout=5_000)
    assert "template photo" in v.notice.text() and "Drop a face photo here" in v.notice.text()
    qtbot.waitUntil(lambda: _images_equal(v.base, v.top), timeout=10_000)
    assert s.result is None and "no edit" in win.solver_panel.status.text()
    # A photo dropped on the viewer becomes the template; the notice goes.
    photo = tmp_path / "face.png"
    cv2.imwrite(str(photo), np.full((64, 64, 3), 128, np.uint8))
    drop_on(v.viewport(), photo)
    assert p.mode_params["makeup"]["template"] == str(photo)
    assert not v.notice.isVisible()
    # A file that is not an image is refused with a dialog; the template stays.
    bad = tmp_path / "notes.png"
    bad.write_text("not an image")
    drop_on(v.viewport(), bad)
    assert [a for a in answers.asked if "template" in a[1]], answers.asked
    assert p.mode_params["makeup"]["template"] == str(photo)
    # Replacement with no source: notice; a clip dropped on the viewer asks what to do.
    win.mode_panel.buttons.button(MODES.index("replacement")).click()
    qtbot.waitUntil(lambda: "source clip" in v.notice.text() and v.notice.isVisible())
    other = tmp_path / "other.mpg"
    shutil.copy(SAMPLE, other)
    answers.answers["Dropped a clip"] = QMessageBox.StandardButton.Yes
    drop_on(v.viewport(), other)
    qtbot.waitUntil(lambda: p.mode_params["replacement"]["source"] == str(other), timeout=30_000)
    assert not v.notice.isVisible()
    assert os_same(p.info.path, SAMPLE), "Yes uses it as the source, it does not open it"
    answers.answers["Dropped a clip"] = QMessageBox.StandardButton.No
    answers.answers["Unsaved"] = QMessageBox.StandardButton.Discard
    drop_on(v.viewport(), other)  # No: open it instead
    qtbot.waitUntil(lambda: not s.opening and os_same(p.info.path, other), timeout=30_000)


def os_same(a, b) -> bool:
    import os

    return os.path.samefile(a, b)
