"""The main window's file side: open (in the background), drag and drop, projects, export,
recent files and crash recovery. A mixin of :class:`app.window.MainWindow`.

Opening never blocks the GUI thread: the session opens the clip on a worker (the reader
decodes the whole stream to index it) and the project changes only once it is ready, so a
file that cannot be used leaves everything as it was, with a message saying why.
"""

from __future__ import annotations

import os
import time

import numpy as np
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QFileDialog, QMessageBox

from app.project import files
from app.project import io as project_io
from tssw.errors import TsswError

VIDEO_EXT = (".mp4", ".mov", ".avi", ".mpg", ".mpeg", ".mkv", ".wmv", ".m4v", ".webm")
IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def frame_ranges(frames) -> str:
    """``[3, 4, 5, 9]`` -> ``"3-5, 9"`` (at most 4 ranges, then "...")."""
    frames = np.asarray(frames, int)
    if len(frames) == 0:
        return ""
    breaks = np.flatnonzero(np.diff(frames) > 1)
    starts = np.r_[frames[0], frames[breaks + 1]]
    stops = np.r_[frames[breaks], frames[-1]]
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in zip(starts, stops, strict=True)]
    return ", ".join(parts[:4]) + (", ..." if len(parts) > 4 else "")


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
            # Writing the settings file takes ~15 ms: not in the pass that adopts the clip.
            QTimer.singleShot(0, self, lambda: (files.add_recent(path), self._refresh_recent()))

    # ---- unsaved changes ---------------------------------------------------------------
    def maybe_save(self, before: str) -> bool:
        """Ask Save / Discard / Cancel when there are unsaved changes; True to go on with
        ``before`` (e.g. "quitting"), False when the user cancelled (or the save failed)."""
        p = self.project
        if p.info is None or not p.dirty or self.quiet:
            return True
        name = os.path.basename(p.path or p.info.path)
        buttons = QMessageBox.StandardButton
        answer = QMessageBox.question(
            self, "Unsaved changes",
            f"Save the changes to {name} before {before}?",
            buttons.Save | buttons.Discard | buttons.Cancel, buttons.Save,
        )  # fmt: skip
        if answer == buttons.Save:
            return self.save_project()
        return answer == buttons.Discard

    def open_path(self, path: str) -> bool:
        """Start opening a video or a project; True when it was started (a video's result
        comes later: ``session.opened``). Unsaved changes are offered to save first."""
        if path.endswith(".json"):
            return self.open_project(path)
        if not self.maybe_save(f"opening {os.path.basename(path)}"):
            return False
        self.session.open(path)
        return True

    def handle_drop(self, path: str) -> bool:
        """A dropped file: a video opens (or becomes the replacement source), a photo in
        makeup mode becomes the template; anything else gets a message, nothing changes."""
        ext = os.path.splitext(path)[1].lower()
        mode = self.project.mode
        if ext in IMAGE_EXT:
            if mode == "makeup":
                return self.use_template(path)
            self.notify("Cannot use this photo",
                        f"{os.path.basename(path)} is a photo: switch to makeup mode to use "
                        "it as the template, or open it with File > Open to edit the "
                        "photo itself (a one-frame clip)")  # fmt: skip
            return False
        if ext == ".json":
            return self.open_project(path)
        if mode == "replacement" and self.project.info is not None and not self.quiet:
            buttons = QMessageBox.StandardButton
            answer = QMessageBox.question(
                self, "Dropped a clip",
                f"Use {os.path.basename(path)} as the replacement source?\n\n"
                "Yes: its face replaces the one in the open clip. No: open it instead.",
                buttons.Yes | buttons.No | buttons.Cancel, buttons.Yes,
            )  # fmt: skip
            if answer == buttons.Cancel:
                return False
            if answer == buttons.Yes:
                self.session.use_source(path)
                return True
        elif mode == "replacement" and self.project.info is not None:
            self.session.use_source(path)
            return True
        return self.open_path(path)

    def use_template(self, path: str) -> bool:
        """Make the photo ``path`` the makeup template once it reads as an image (a dialog
        says why not; the project is then untouched)."""
        import cv2

        if cv2.imread(path) is None:
            self.notify("Cannot use this photo as the template",
                        f"{os.path.basename(path)} cannot be read as an image")  # fmt: skip
            return False
        from app.project import undo_params

        undo_params.change(self.session.undo, self.project, ("param", "makeup", "template"),
                           path, mergeable=False)  # fmt: skip
        return True

    def dragEnterEvent(self, event) -> None:  # noqa: N802
        if event.mimeData().hasUrls():
            event.setDropAction(Qt.DropAction.CopyAction)
            event.accept()

    def dropEvent(self, event) -> None:  # noqa: N802
        urls = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if urls:
            event.setDropAction(Qt.DropAction.CopyAction)
            event.accept()
            self.handle_drop(urls[0])

    def open_dialog(self) -> None:
        videos = " ".join(f"*{e}" for e in VIDEO_EXT)
        photos = " ".join(f"*{e}" for e in IMAGE_EXT)
        path, _ = QFileDialog.getOpenFileName(
            self, "Open video or photo", "",
            f"Videos and photos ({videos} {photos});;Videos ({videos});;Photos ({photos})",
        )  # fmt: skip
        if path:
            self.open_path(path)

    def open_project_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open project", "", "Projects (*.json)")
        if path:
            self.open_project(path)

    def open_project(self, path: str) -> bool:
        """Read a project file and start opening its clip; False (with one message) when the
        file is not a usable project: the whole file is validated first and nothing of it
        is applied then. The landmarks and settings are applied once the clip is open."""
        try:
            data = project_io.read(path)
        except TsswError as exc:
            self.notify("Cannot open the project", str(exc))
            return False
        clip = project_io.locate_clip(data, path)
        if clip is None:
            clip = self._relink(data["clip"]["path"])
            if clip is None:
                self.notify("Cannot open the project",
                            f"its clip {data['clip']['path']} is missing")  # fmt: skip
                return False
        data["clip"]["path"] = clip
        if not self.maybe_save(f"opening {os.path.basename(path)}"):
            return False
        self._open_document(data, path)
        return True

    def _relink(self, missing: str) -> str | None:
        """Ask where a project's missing clip is now (None: the user gave up)."""
        if self.quiet:
            return None
        buttons = QMessageBox.StandardButton
        answer = QMessageBox.question(
            self, "Clip not found",
            f"The project's clip {missing} is missing. Find it?",
            buttons.Yes | buttons.Cancel, buttons.Yes,
        )  # fmt: skip
        if answer != buttons.Yes:
            return None
        exts = " ".join(f"*{e}" for e in VIDEO_EXT + IMAGE_EXT)
        found, _ = QFileDialog.getOpenFileName(
            self, f"Find {os.path.basename(missing)}", "", f"Clips ({exts})"
        )
        return found or None

    def _open_document(self, data: dict, path: str | None, recovered: str | None = None):
        """Open the clip of the validated project ``data``, then apply ``data`` to it.
        ``recovered``: the orphaned autosave it came from (deleted once applied)."""

        def apply() -> None:
            try:
                project_io.apply(self.project, data, modified=recovered is not None)
            except TsswError as exc:
                self.notify("Cannot open the project", str(exc))
                self.session.start_analysis()
                return
            self.project.path = path
            if not self.project.analysed.all():
                self.session.start_analysis()
            if recovered is not None:
                self.autosave_now()  # this window's own autosave holds the work now
                files.discard_autosave(recovered)
                self.statusBar().showMessage("recovered the unsaved work", 8000)
            elif path is not None:
                files.add_recent(path)
                self._refresh_recent()

        self.session.open(data["clip"]["path"], analyse=False, then=apply)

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
        self.autosaver.clear()
        files.add_recent(path)
        self._refresh_recent()
        return True

    def export_dialog(self) -> None:
        """Export the video; if some frames have no landmarks yet (the analysis is still
        running, or failed there), say which would be unedited and ask first."""
        from app.workers.export import export_dialog

        missing = np.flatnonzero(~self.project.analysed) if self.project.info else []
        if len(missing) == 0 or self.quiet:
            export_dialog(self)
            return
        running = self.session.analysis_worker is not None
        buttons = QMessageBox.StandardButton
        where = f"{len(missing)} of {self.project.frame_count} frames ({frame_ranges(missing)})"
        if running:
            answer = QMessageBox.question(
                self, "Export: analysis not finished",
                f"The landmark analysis is still running: {where} have no landmarks yet "
                "and would be exported unedited.\n\nWait for the analysis to finish and "
                "then export? (No exports now, with those frames unedited.)",
                buttons.Yes | buttons.No | buttons.Cancel, buttons.Yes,
            )  # fmt: skip
        else:
            answer = QMessageBox.question(
                self, "Export: frames without landmarks",
                f"{where} have no landmarks and would be exported unedited. Export anyway?",
                buttons.No | buttons.Cancel, buttons.Cancel,
            )  # fmt: skip
        if answer == buttons.No:
            export_dialog(self)
        elif answer == buttons.Yes and running:
            self._export_after_analysis()

    def _export_after_analysis(self) -> None:
        """Show the analysis' own progress; export when it is done (Cancel: no export)."""
        from PySide6.QtWidgets import QProgressDialog

        from app.workers.export import export_dialog

        s, n = self.session, self.project.frame_count
        dialog = QProgressDialog("Finishing the landmark analysis before the export...",
                                 "Cancel", 0, n, self)  # fmt: skip
        dialog.setWindowTitle("Export")
        dialog.setMinimumDuration(0)
        dialog.setValue(int(self.project.analysed.sum()))
        dialog.show()

        def progress(done: int, total: int) -> None:
            dialog.setMaximum(total)
            dialog.setValue(done)

        def finished() -> None:
            cleanup()
            if self.project.analysed.all():
                export_dialog(self)
            else:
                self.notify("Export", "the landmark analysis did not finish: nothing exported")

        def cleanup() -> None:
            s.analysis_progress.disconnect(progress)
            s.analysis_done.disconnect(finished)
            dialog.canceled.disconnect(cleanup)
            dialog.reset()
            dialog.close()

        s.analysis_progress.connect(progress)
        s.analysis_done.connect(finished)
        dialog.canceled.connect(cleanup)
        self.export_wait = dialog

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

    def offer_recovery(self) -> bool:
        """Offer back the unsaved work of an editor that did not exit cleanly; True when
        the user accepted and it is being restored (then nothing else should be opened)."""
        orphans = files.orphaned_autosaves()
        if not orphans or self.quiet:
            return False
        path = orphans[0]
        try:
            data = project_io.read(path)
        except TsswError as exc:
            self.notify("Cannot recover the autosave", str(exc))
            files.discard_autosave(path)
            return False
        name = os.path.basename(data["project_path"] or data["clip"]["path"])
        when = time.strftime("%H:%M:%S on %d %b", time.localtime(os.path.getmtime(path)))
        buttons = QMessageBox.StandardButton
        answer = QMessageBox.question(
            self, "Recover unsaved work",
            f"TSSW Studio did not exit cleanly. Recover the unsaved work on {name} "
            f"(autosaved at {when})?\n\nNo deletes it.",
            buttons.Yes | buttons.No, buttons.Yes,
        )  # fmt: skip
        if answer != buttons.Yes:
            files.discard_autosave(path)
            return False
        self._open_document(data, data["project_path"], recovered=path)
        return True
