"""Editor: an autosaved project is offered back after an unclean exit."""

from __future__ import annotations

import os

from PySide6.QtWidgets import QMessageBox

from tests.app_fixtures import (  # noqa: F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_open,
    window,
)


def test_autosave_is_recovered_after_a_crash(qtbot, window, monkeypatch):  # noqa: F811
    from app.project import files
    from app.window import MainWindow

    open_sample(qtbot, window)
    window.project.set_params(alpha=2.5)
    assert window.project.dirty
    assert files.autosave(window.project)
    path = files.pending_recovery()
    assert path is not None and os.path.exists(path)

    # A new session (the first "crashed": its autosave is still there) offers recovery.
    asked = []
    monkeypatch.setattr(
        QMessageBox, "question", lambda *a, **k: asked.append(a) or QMessageBox.StandardButton.Yes
    )
    second = MainWindow(quiet=True, allow_gl=False)
    qtbot.addWidget(second)
    second.quiet = False
    second.offer_recovery()
    assert asked, "the user was asked"
    qtbot.waitUntil(lambda: second.project.info is not None, timeout=60_000)
    qtbot.waitUntil(lambda: second.project.alpha == 2.5, timeout=10_000)
    assert second.project.path is None  # Save must not overwrite the recovery file
    second.close()
    assert files.pending_recovery() is None  # a clean exit leaves nothing to recover


def test_declining_recovery_discards_the_autosave(qtbot, window, monkeypatch):  # noqa: F811
    from app.project import files

    open_sample(qtbot, window)
    window.project.set_params(beta=7.0)
    assert files.autosave(window.project)
    monkeypatch.setattr(QMessageBox, "question", lambda *a, **k: QMessageBox.StandardButton.No)
    window.quiet = False
    window.offer_recovery()
    assert files.pending_recovery() is None
    assert window.project.beta == 7.0  # the open project is untouched
