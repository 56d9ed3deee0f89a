"""Settings, recent files and autosave (QSettings; the autosave is a project file)."""

from __future__ import annotations

import os

from PySide6.QtCore import QSettings, QStandardPaths

from app.project import io as project_io
from app.project.model import Project

MAX_RECENT = 8


def settings() -> QSettings:
    return QSettings("TSSW", "TSSW Studio")


def recent_files() -> list[str]:
    value = settings().value("recent", [])
    if isinstance(value, str):
        value = [value]
    return [p for p in (value or []) if os.path.exists(p)]


def add_recent(path: str) -> None:
    path = os.path.abspath(path)
    files = [path] + [p for p in recent_files() if p != path]
    settings().setValue("recent", files[:MAX_RECENT])


def autosave_path() -> str:
    folder = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, "autosave.tssw.json")


def autosave(project: Project) -> bool:
    """Write the recovery file when there are unsaved changes; True if written."""
    if project.info is None or not project.dirty:
        return False
    project_io.save(project, autosave_path())
    return True


def clear_autosave() -> None:
    """Called on a clean exit: there is nothing to recover."""
    path = autosave_path()
    if os.path.exists(path):
        os.unlink(path)


def pending_recovery() -> str | None:
    """The autosave left by a session that did not exit cleanly, if any."""
    path = autosave_path()
    return path if os.path.exists(path) else None
