"""Fixtures shared by the editor's tests (``tests/test_app_*.py`` import them).

Every editor test runs offscreen with isolated settings and fails if it leaves a worker or
a pool thread running (napari's rule: no dangling threads).
"""

from __future__ import annotations

import os
import pathlib
import time

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / "resources/sample/grid_bbaf2n.mpg"


@pytest.fixture
def no_dangling_threads(qapp):
    """Fail the test if a superqt worker or a QThreadPool thread is still busy after it."""
    from PySide6.QtCore import QThreadPool
    from superqt.utils._qthreading import WorkerBase

    yield
    pool = QThreadPool.globalInstance()
    deadline = time.monotonic() + 2.0
    while (WorkerBase._worker_set or pool.activeThreadCount()) and time.monotonic() < deadline:
        qapp.processEvents()
        time.sleep(0.01)
    running = list(WorkerBase._worker_set)
    active = pool.activeThreadCount()
    assert not running and active == 0, f"dangling workers {running}, {active} active threads"


@pytest.fixture
def isolated_settings(tmp_path, qapp, monkeypatch, tmp_path_factory):
    """Settings, and the landmark cache (the editor keeps whole analyses there), of this
    test alone: every test's first open analyses its clip. The cache is not in
    ``tmp_path``, which tests expect to hold only what they wrote."""
    from PySide6.QtCore import QSettings, QStandardPaths

    monkeypatch.setenv("TSSW_CACHE", str(tmp_path_factory.mktemp("cache")))

    qapp.setOrganizationName("TSSW-test")
    qapp.setApplicationName("TSSW Studio test")
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(tmp_path))
    QStandardPaths.setTestModeEnabled(True)
    yield tmp_path


@pytest.fixture
def window(qtbot, isolated_settings, no_dangling_threads):
    """A shown main window (no clip yet); closed, with its workers stopped, afterwards."""
    from app.window import MainWindow

    win = MainWindow(quiet=True, allow_gl=False)
    qtbot.addWidget(win)
    win.resize(1400, 900)
    win.show()
    yield win
    win.close()


def drop_file(qtbot, win, path) -> None:
    """Simulate dropping ``path`` on the window (a real QDropEvent through Qt)."""
    from PySide6.QtCore import QMimeData, QPoint, Qt, QUrl
    from PySide6.QtGui import QDragEnterEvent, QDropEvent
    from PySide6.QtWidgets import QApplication

    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    pos = QPoint(win.width() // 2, win.height() // 2)
    enter = QDragEnterEvent(pos.toPointF(), Qt.DropAction.CopyAction, mime,
                            Qt.MouseButton.LeftButton,
                            Qt.KeyboardModifier.NoModifier)  # fmt: skip
    QApplication.sendEvent(win, enter)
    assert enter.isAccepted()
    drop = QDropEvent(pos.toPointF(), Qt.DropAction.CopyAction, mime,
                      Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier)  # fmt: skip
    QApplication.sendEvent(win, drop)


def wait_open(qtbot, win, timeout=30_000) -> None:
    """Wait until the clip being opened (on a worker) is in the project or was refused."""
    qtbot.waitUntil(lambda: not win.session.opening, timeout=timeout)


def open_sample(qtbot, win, timeout=60_000) -> None:
    """Drop the sample clip and wait until its landmarks are analysed and a preview shows."""
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    assert win.project.info is not None, win.messages

    def analysed():
        assert win.project.analysed.all(), (
            f"{win.project.analysed.sum()} frames analysed; messages {win.messages}"
        )

    qtbot.waitUntil(analysed, timeout=timeout)
    qtbot.waitUntil(lambda: win.session.analysis_worker is None, timeout=timeout)
    wait_preview(qtbot, win)


def wait_preview(qtbot, win, t=None, timeout=20_000, full=True):
    """Wait for a preview of the current frame (or ``t``) with the current parameters;
    with ``full`` wait for the final stage (the whole warm-up, not the fast first one)."""

    def ready():
        r = win.session.result
        spec = win.session.spec()
        want = win.project.current_frame if t is None else t
        if r is None or r.t != want or spec is None or not _fresh(win, spec):
            return False
        if full and r.fast_guard:
            return False  # the first stage of a new mode: the export's frame follows
        if not full or r.P is None or r.reused_state:
            return True
        return r.warmup >= min(win.session.warmup, want)

    qtbot.waitUntil(ready, timeout=timeout)
    return win.session.result


def _fresh(win, spec) -> bool:
    req = win.session._last_answered
    return req is not None and req.preview == spec and req.t == win.project.current_frame


def changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(np.any(a != b, axis=2)))


class UserAnswers:
    """The answers a user gives to the editor's message boxes, and what was asked.

    ``answers`` maps a word of the box's title (e.g. "Recover", "Unsaved") to the button
    clicked; boxes with no matching entry get their default button. ``asked`` records
    ``(kind, title, text)`` of every box shown.
    """

    def __init__(self) -> None:
        self.answers: dict[str, object] = {}
        self.asked: list[tuple[str, str, str]] = []

    def box(self, kind):
        from PySide6.QtWidgets import QMessageBox

        def show(parent, title, text, buttons=None, default=None, *a, **k):
            self.asked.append((kind, str(title), str(text)))
            for word, answer in self.answers.items():
                if word.lower() in str(title).lower():
                    return answer
            if default not in (None, QMessageBox.StandardButton.NoButton):
                return default
            return QMessageBox.StandardButton.Ok

        return show


@pytest.fixture
def as_user(qapp, tmp_path, monkeypatch, no_dangling_threads):
    """Start the editor through ``app.main.main`` as a user does (same argument parsing,
    recovery offer and first open), with the user's data and settings folders in
    ``tmp_path`` and message boxes answered from ``answers``. ``QApplication.exec`` returns
    at once so the test's own event loop drives the editor.

    Yields ``(start, answers)``: ``start(argv)`` returns the new main window.
    """
    from PySide6.QtCore import QSettings, QStandardPaths
    from PySide6.QtWidgets import QApplication, QMessageBox
    from shiboken6 import getCppPointer

    import app.main
    from app.window import MainWindow

    for var, sub in (("XDG_DATA_HOME", "data"), ("XDG_CONFIG_HOME", "config")):
        (tmp_path / sub).mkdir(exist_ok=True)
        monkeypatch.setenv(var, str(tmp_path / sub))
    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))  # analyses of this test alone
    QStandardPaths.setTestModeEnabled(False)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope,
                      str(tmp_path / "config"))  # fmt: skip
    answers = UserAnswers()
    for kind in ("question", "warning", "information", "critical"):
        monkeypatch.setattr(QMessageBox, kind, answers.box(kind))
    monkeypatch.setattr(QApplication, "exec", lambda *a: 0)
    started: list = []

    def windows():
        return {getCppPointer(w)[0]: w for w in QApplication.topLevelWidgets()
                if isinstance(w, MainWindow)}  # fmt: skip

    def start(argv=()):
        before = windows()
        code = app.main.main(list(argv))
        new = [w for ptr, w in windows().items() if ptr not in before]
        started.extend(new)
        assert code == 0 and len(new) == 1, (code, new)
        return new[0]

    yield start, answers
    for win in started:
        if win.isVisible():
            answers.answers.setdefault("Unsaved", QMessageBox.StandardButton.Discard)
            win.close()
        win.deleteLater()
    QStandardPaths.setTestModeEnabled(True)
