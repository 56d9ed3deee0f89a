"""Settings, recent files and autosave (QSettings; the autosave is a project file).

Each editor window autosaves to its own file and holds a lock on it, so a second window
never offers to recover (or deletes) the live session of the first.
"""

from __future__ import annotations

import contextlib
import copy
import os
import uuid

try:
    import fcntl
except ImportError:  # pragma: no cover (Windows)
    fcntl = None

from PySide6.QtCore import QSettings, QStandardPaths

from app.project import io as project_io
from app.project.model import Project
from tssw.errors import TsswError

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


def autosave_folder() -> str:
    folder = os.path.join(
        QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation),
        "autosave",
    )
    os.makedirs(folder, exist_ok=True)
    return folder


def _try_lock(path: str):
    """An open file holding an exclusive lock on ``path``, or None if another process
    holds it. The lock dies with the process (kill -9 included)."""
    fh = open(path, "a+")  # noqa: SIM115 (kept open: it is the lock)
    if fcntl is None:  # no advisory locks here: the file's existence is the lock
        return fh
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    return fh


class Autosave:
    """One window's recovery file, ``<id>.tssw.json`` in :func:`autosave_folder`, and the
    lock ``<id>.lock`` the window holds for its life. Another window never offers (or
    deletes) a recovery file whose lock is held; a crash releases the lock, so the next
    start finds the file orphaned and offers it."""

    def __init__(self) -> None:
        self.id = uuid.uuid4().hex[:12]
        folder = autosave_folder()
        self.path = os.path.join(folder, f"{self.id}.tssw.json")
        self._lock_path = os.path.join(folder, f"{self.id}.lock")
        self._lock = _try_lock(self._lock_path)
        self._writer = None  # the background write in flight (a thread)
        self._error = None  # what the last background write raised, reported at the next

    def write(self, project: Project, background: bool = False) -> bool:
        """Write the recovery file when there are unsaved changes; True if written.

        The project is snapshotted here (on the caller's thread); with ``background`` the
        JSON text is made and written (fsync, rename) on a thread, so the GUI thread does
        not wait for the disk: ~50 ms of a 300-frame clip's autosave. A failure of that
        write is raised by the next call."""
        self.flush()
        if project.info is None or not project.dirty:
            return False
        doc = project_io.to_dict(project, True, None)
        if not background:
            project_io.write_document(self.path, doc)
            return True
        import threading

        # the document's lists are its own; the mode settings are the project's dict
        doc["mode_params"] = copy.deepcopy(doc["mode_params"])

        def run() -> None:
            try:
                project_io.write_document(self.path, doc)
            except (TsswError, OSError) as exc:
                self._error = exc

        self._writer = threading.Thread(target=run, name="tssw-autosave", daemon=True)
        self._writer.start()
        return True

    def flush(self) -> None:
        """Wait for a background write; raise what it raised."""
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.join()
        error, self._error = self._error, None
        if error is not None:
            raise error

    def clear(self) -> None:
        """Nothing to recover (saved, discarded, or a clean exit): remove the file."""
        with contextlib.suppress(TsswError, OSError):
            self.flush()  # a write still in flight would bring the file back
        if os.path.exists(self.path):
            os.unlink(self.path)

    def close(self) -> None:
        """A clean exit: remove the file and release the lock."""
        self.clear()
        self.release()

    def release(self) -> None:
        """Release the lock and keep the file (an exit asked by a signal: the next start
        offers it, as after a crash)."""
        with contextlib.suppress(TsswError, OSError):
            self.flush()
        if self._lock is not None:
            self._lock.close()
            self._lock = None
            if os.path.exists(self._lock_path):
                os.unlink(self._lock_path)


def orphaned_autosaves() -> list[str]:
    """Recovery files left by editors that did not exit cleanly (their lock is free),
    newest first. Files of running editors are never listed."""
    folder = autosave_folder()
    found = []
    for name in os.listdir(folder):
        if not name.endswith(".tssw.json"):
            continue
        path = os.path.join(folder, name)
        lock = _try_lock(os.path.join(folder, name[: -len(".tssw.json")] + ".lock"))
        if lock is None:
            continue  # a live editor's
        lock.close()
        found.append(path)
    return sorted(found, key=os.path.getmtime, reverse=True)


def discard_autosave(path: str) -> None:
    """Remove an orphaned recovery file and its lock file."""
    for p in (path, path[: -len(".tssw.json")] + ".lock"):
        if os.path.exists(p):
            os.unlink(p)
