"""Editor: unsaved work survives a crash, and is never lost or mixed up between windows.

Started as a user does (``app.main.main``; the crashing session in its own process,
killed with SIGKILL), with the user's data folders in a temporary directory.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
from PySide6.QtWidgets import QMessageBox

from tests.app_fixtures import SAMPLE, as_user, no_dangling_threads  # noqa: F401

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YES = QMessageBox.StandardButton.Yes


def _autosaves(tmp_path):
    folder = tmp_path / "data" / "TSSW" / "TSSW Studio" / "autosave"
    return sorted(folder.glob("*.tssw.json")) if folder.exists() else []


def _edited_session(tmp_path, clip):
    """A user's session in a subprocess (``tests._crash_session``), once it has edited:
    ``(process, log path)``."""
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", PYTHONPATH=ROOT)
    log = tmp_path / "session.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "tests._crash_session", str(clip)],
                                cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while "EDITED" not in log.read_text() and proc.poll() is None:
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        assert "EDITED" in log.read_text(), log.read_text()
    except BaseException:
        proc.kill()
        proc.wait(30)
        raise
    return proc, log


def _crash_after_editing(tmp_path, clip) -> None:
    """Run a user's session in a subprocess, wait for its autosave, kill -9 it."""
    proc, log = _edited_session(tmp_path, clip)
    try:
        edited = time.monotonic()
        # The autosave follows a few seconds after the last change, not a minute later.
        while time.monotonic() - edited < 15:
            files = _autosaves(tmp_path)
            if files and b"beauty" in files[0].read_bytes():
                break
            time.sleep(0.1)
        assert _autosaves(tmp_path), "no autosave within 15 s of the edits"
        assert time.monotonic() - edited < 10
        time.sleep(0.5)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)


def test_kill_9_then_restart_restores_the_session(qtbot, tmp_path, as_user):  # noqa: F811
    start, answers = as_user
    clip = tmp_path / "my clip.mpg"
    shutil.copy(SAMPLE, clip)
    _crash_after_editing(tmp_path, clip)
    (saved,) = _autosaves(tmp_path)
    assert (os.stat(saved).st_mode & 0o777) == (0o666 & ~_umask())

    answers.answers["Recover"] = YES
    win = start([])  # no argument: the sample would open, but the recovery wins
    assert [a for a in answers.asked if "Recover" in a[1]], answers.asked
    p = win.project
    qtbot.waitUntil(lambda: p.info is not None and p.mode == "beauty", timeout=60_000)
    qtbot.wait(300)  # nothing else may open over the recovered clip
    assert os.path.samefile(p.info.path, clip)
    assert not win.session.opening
    assert p.mode_params["beauty"]["strength"] == 0.35
    assert p.alpha == 2.5
    assert (p.in_point, p.out_point, p.current_frame) == (5, 60, 30)
    assert set(p.landmark_edits) == {10}
    moved = p.landmark_edits[10][30] - p.detected[10][30]
    assert np.allclose(moved, (4.0, -3.0), atol=0.01), moved
    assert p.analysed.all() and win.session.analysis_worker is None  # stored, not re-run
    # Still unsaved work: marked in the title, in this window's own autosave, and the
    # orphan it came from is gone (a third start offers nothing).
    assert p.dirty and win.isWindowModified() and "[*]" in win.windowTitle()
    (own,) = _autosaves(tmp_path)
    assert own != saved and b"beauty" in own.read_bytes()
    from app.project import files

    assert files.orphaned_autosaves() == []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_windows_keep_their_own_autosaves(qtbot, tmp_path, as_user):  # noqa: F811
    """A second editor never offers (nor deletes) the live session of the first; a clean
    exit of one leaves the other's autosave."""
    from app.project import files

    start, answers = as_user
    first = start([])
    qtbot.waitUntil(lambda: first.project.analysed.any(), timeout=60_000)
    assert not first.project.dirty, "opening a clip alone is not a change"
    assert not first.isWindowModified()
    first.solver_panel.beta.setValue(7.0)
    assert first.project.dirty and first.isWindowModified()
    first.autosave_now()
    (live,) = _autosaves(tmp_path)
    answers.answers["Recover"] = YES
    second = start([])
    assert not [a for a in answers.asked if "Recover" in a[1]], "offered a live session"
    assert files.orphaned_autosaves() == []
    qtbot.waitUntil(lambda: second.project.info is not None, timeout=60_000)
    second.close()
    assert live.exists(), "a clean exit of the second deleted the first's autosave"
    answers.answers["Unsaved"] = QMessageBox.StandardButton.Discard
    first.close()
    assert not live.exists()


def test_quit_open_and_drop_ask_about_unsaved_work(qtbot, tmp_path, as_user):  # noqa: F811
    from tests.app_fixtures import drop_file

    start, answers = as_user
    win = start([])
    qtbot.waitUntil(lambda: win.project.analysed.any(), timeout=60_000)
    win.solver_panel.alpha.setValue(3.0)
    assert "*" in win.windowTitle().replace("[*]", "*") and win.isWindowModified()
    buttons = QMessageBox.StandardButton
    # Quit -> Cancel: the window stays, nothing is lost.
    answers.answers["Unsaved"] = buttons.Cancel
    win.close()
    assert win.isVisible() and win.project.alpha == 3.0
    # Drop another clip -> Cancel: nothing opens.
    other = tmp_path / "other.mpg"
    shutil.copy(SAMPLE, other)
    drop_file(qtbot, win, other)
    assert not win.session.opening and win.project.alpha == 3.0
    asked = [a for a in answers.asked if "Unsaved" in a[1]]
    assert len(asked) == 2 and "quitting" in asked[0][2] and "other.mpg" in asked[1][2]
    # Open -> Save: saved to the project file chosen, then the clip opens.
    project = tmp_path / "work.json"
    from PySide6.QtWidgets import QFileDialog

    qtbot_patch = [(str(project), "")]
    orig = QFileDialog.getSaveFileName
    QFileDialog.getSaveFileName = staticmethod(lambda *a, **k: qtbot_patch[0])
    try:
        answers.answers["Unsaved"] = buttons.Save
        assert win.open_path(str(other))
    finally:
        QFileDialog.getSaveFileName = orig
    assert project.exists() and b'"alpha":3.0' in project.read_bytes()
    qtbot.waitUntil(lambda: not win.session.opening, timeout=60_000)
    assert os.path.samefile(win.project.info.path, other)
    assert not win.project.dirty and not win.isWindowModified()


def test_sigterm_right_after_an_edit_keeps_it_for_recovery(qtbot, tmp_path, as_user):  # noqa: F811
    """A logout or ``kill`` (SIGTERM) within the autosave's 3 s pause: the editor writes the
    recovery file, releases its lock and exits 143 at once; the next start restores it."""
    start, answers = as_user
    clip = tmp_path / "clip.mpg"
    shutil.copy(SAMPLE, clip)
    proc, log = _edited_session(tmp_path, clip)
    try:
        assert not _autosaves(tmp_path), "autosaved already: the test would prove nothing"
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    text = log.read_text()
    assert code == 128 + signal.SIGTERM, (code, text)
    assert "leaked" not in text and "Traceback" not in text, text
    (saved,) = _autosaves(tmp_path)
    assert b"beauty" in saved.read_bytes()
    assert not list(saved.parent.glob("*.lock")), "the lock file was left behind"

    answers.answers["Recover"] = YES
    win = start([])
    p = win.project
    qtbot.waitUntil(lambda: p.info is not None and p.mode == "beauty", timeout=60_000)
    assert os.path.samefile(p.info.path, clip)
    assert p.mode_params["beauty"]["strength"] == 0.35 and p.alpha == 2.5
    assert (p.in_point, p.out_point, p.current_frame) == (5, 60, 30)
    assert set(p.landmark_edits) == {10}
