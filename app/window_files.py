"""The main window's file side: open (in the background), drag and drop, projects, export,
recent files and crash recovery. A mixin of :class:`app.window.MainWindow`.

Opening never blocks the GUI thread: the session opens the clip on a worker (the reader
decodes the whole stream to index it) and the project changes only once it is ready, so a
file that cannot be used leaves everything as it was, with a message saying why.
"""

from __future__ import annotations

import os

from PySide6.QtWidgets import QFileDialog, QMessageBox

from app.project import files
from app.project import io as project_io
from tssw.errors import TsswError

VIDEO_EXT = (".mp4", ".mov", ".avi", ".mpg", ".mpeg", ".mkv", ".wmv", ".m4v", ".webm")
IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


class FileActions:
    """Needs ``self.session``, ``self.project``, ``self.notify``, ``self.recent_menu``,
    ``self.progress`` and ``self.statusBar()`` from the window."""

    def _wire_files(self) -> None:
        s = self.session
        s.open_started.connect(self._open_started)
        s.opened.connect(self._opened)

    def _open_started(self, path: str) -> None:
        self.progress.setRange(0, 0)  # busy: the index build has no progress to report
        self.progress.setFormat("opening...")
        self.progress.show()
        self.statusBar().showMessage(f"opening {os.path.basename(path)}...")

    def _opened(self, path: str, ok: bool) -> None:
        self.progress.setFormat("landmarks %p%")
        if self.session.analysis_worker is None:
            self.progress.hide()
        self.statusBar().clearMessage()
        if ok and not path.endswith(".json"):
            files.add_recent(path)
            self._refresh_recent()

    def open_path(self, path: str) -> bool:
        """Start opening a video or a project; True when it was started (a video's result
        comes later: ``session.opened``)."""
        if path.endswith(".json"):
            return self.open_project(path)
        self.session.open(path)
        return True

    def handle_drop(self, path: str) -> bool:
        """A dropped file: a video opens (or becomes the replacement source), a photo in
        makeup mode becomes the template; anything else gets a message, nothing changes."""
        ext = os.path.splitext(path)[1].lower()
        mode = self.project.mode
        if ext in IMAGE_EXT:
            if mode == "makeup":
                self.project.set_mode_param("template", path, "makeup")
                return True
            self.notify("Cannot use this photo",
                        f"{os.path.basename(path)} is a photo: switch to makeup mode to use "
                        "it as the template (the editor opens videos)")  # fmt: skip
            return False
        if ext == ".json":
            return self.open_project(path)
        if mode == "replacement" and self.project.info is not None:
            self.session.use_source(path)
            return True
        return self.open_path(path)

    def dragEnterEvent(self, event) -> None:  # noqa: N802
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802
        urls = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if urls:
            event.acceptProposedAction()
            self.handle_drop(urls[0])

    def open_dialog(self) -> None:
        exts = " ".join(f"*{e}" for e in VIDEO_EXT)
        path, _ = QFileDialog.getOpenFileName(self, "Open video", "", f"Videos ({exts})")
        if path:
            self.open_path(path)

    def open_project_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open project", "", "Projects (*.json)")
        if path:
            self.open_project(path)

    def open_project(self, path: str) -> bool:
        """Read a project file and start opening its clip; False (with a message) when the
        file is not a usable project. The file's landmarks and settings are applied once
        the clip is open."""
        try:
            data = project_io.read(path)
        except TsswError as exc:
            self.notify("Cannot open the project", str(exc))
            return False

        def apply() -> None:
            try:
                project_io.apply(self.project, data)
            except TsswError as exc:
                self.notify("Cannot open the project", str(exc))
                self.session.start_analysis()
                return
            self.project.path = path
            if not self.project.analysed.all():
                self.session.start_analysis()
            files.add_recent(path)
            self._refresh_recent()

        self.session.open(data["clip"]["path"], analyse=False, then=apply)
        return True

    def save_project(self) -> bool:
        if self.project.path is None:
            return self.save_project_as()
        return self._save(self.project.path)

    def save_project_as(self) -> bool:
        path, _ = QFileDialog.getSaveFileName(self, "Save project", "", "Projects (*.json)")
        return bool(path) and self._save(path)

    def _save(self, path: str) -> bool:
        try:
            project_io.save(self.project, path)
        except (TsswError, OSError) as exc:
            self.notify("Cannot save the project", str(exc))
            return False
        self.project.path, self.project.dirty = path, False
        files.add_recent(path)
        self._refresh_recent()
        return True

    def export_dialog(self) -> None:
        from app.workers.export import export_dialog

        export_dialog(self)

    def export_landmarks_dialog(self) -> None:
        from app.workers.export import export_landmarks_dialog

        export_landmarks_dialog(self)

    def export_measurements_dialog(self) -> None:
        from app.workers.export import export_measurements_dialog

        export_measurements_dialog(self)

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        for path in files.recent_files():
            act = self.recent_menu.addAction(os.path.basename(path))
            act.setToolTip(path)
            act.triggered.connect(lambda _=False, p=path: self.open_path(p))

    def offer_recovery(self) -> None:
        path = files.pending_recovery()
        if path is None or self.quiet:
            return
        answer = QMessageBox.question(
            self, "Recover", "TSSW Studio did not exit cleanly. Recover the autosaved project?"
        )
        if answer == QMessageBox.StandardButton.Yes:
            recovered = self.open_project(path)
            if recovered:
                # Never overwrite the recovery file by Save: the project applies later.
                self.session.opened.connect(self._forget_recovery_path)
        else:
            files.clear_autosave()

    def _forget_recovery_path(self, _path: str, _ok: bool) -> None:
        self.session.opened.disconnect(self._forget_recovery_path)
        self.project.path = None
