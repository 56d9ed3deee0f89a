"""The main window's render queue side: File > Add to queue, Batch..., Save preset...
A mixin of :class:`app.window.MainWindow`; the queue itself is
:class:`app.workers.render_queue.RenderQueue` (the batch code), shown in a dock.

The current clip is queued with the editor's landmarks (hand corrections included, written
to a landmarks file for the job) and its in/out points; clips chosen with Batch... are
tracked (cached) like ``tssw batch`` does.
"""

from __future__ import annotations

import os
import tempfile

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFileDialog

from app.project import files
from app.views.queue_view import QueueView
from app.workers.render_queue import RenderQueue, current_preset
from tssw import presets
from tssw.errors import TsswError


class QueueActions:
    """Needs ``self.project``, ``self.session``, ``self.notify`` and ``self._dock``."""

    def _queue_dock(self) -> None:
        self.render_queue = RenderQueue(self)
        self.queue_view = QueueView(self.render_queue)
        self.queue_dock = self._dock("Render queue", self.queue_view,
                                     Qt.DockWidgetArea.BottomDockWidgetArea)  # fmt: skip
        self.render_queue.added.connect(lambda _row: self.queue_dock.show())

    def _ask_folder(self, title: str) -> str | None:
        start = str(files.settings().value("queue_folder", "") or "")
        folder = QFileDialog.getExistingDirectory(self, title, start)
        if folder:
            files.settings().setValue("queue_folder", folder)
        return folder or None

    def _look(self):
        try:
            return current_preset(self.project)
        except (TsswError, ValueError) as exc:
            self.notify("Cannot queue", str(exc))
            return None

    def add_to_queue(self, outdir: str | None = None) -> list[int]:
        """Queue the open clip with the current settings (asks for the output folder)."""
        p = self.project
        if p.info is None:
            self.notify("Cannot queue", "there is no clip open")
            return []
        look = self._look()
        outdir = outdir if isinstance(outdir, str) else None  # the menu passes ``checked``
        outdir = outdir or (look and self._ask_folder("Render into folder"))
        if look is None or not outdir:
            return []
        landmarks = None
        spec = self.session.spec()
        if spec is not None:
            from app.workers.export import landmark_sequence
            from tssw.landmarks import io

            fd, landmarks = tempfile.mkstemp(suffix=".json", prefix="tssw-queue-landmarks-")
            os.close(fd)
            io.save_json(landmark_sequence(p, spec), landmarks)
        n = p.frame_count
        whole = p.in_point <= 0 and p.out_point >= n - 1
        rng = None if whole else f"{p.in_point}:{p.out_point + 1}"
        try:
            return self.render_queue.add([p.info.path], outdir, look, frame_range=rng,
                                         landmarks=landmarks, cleanup=landmarks)  # fmt: skip
        except (TsswError, ValueError) as exc:
            self.notify("Cannot queue", str(exc))
            return []

    def batch_dialog(self, inputs=None, outdir: str | None = None) -> list[int]:
        """Queue clips (chosen files, or a folder when none is chosen) with the current
        settings into an output folder."""
        look = self._look()
        if look is None:
            return []
        if not isinstance(inputs, list | tuple):  # from the menu (Qt passes ``checked``)
            chosen, _ = QFileDialog.getOpenFileNames(self, "Clips to render", "",
                                                     "Videos (*.mp4 *.mov *.m4v *.mkv *.avi "
                                                     "*.mpg *.mpeg *.webm)")  # fmt: skip
            inputs = chosen or [QFileDialog.getExistingDirectory(self, "Or a folder of clips")]
            inputs = [i for i in inputs if i]
        outdir = outdir if isinstance(outdir, str) else None
        outdir = outdir or (inputs and self._ask_folder("Render into folder"))
        if not inputs or not outdir:
            return []
        try:
            return self.render_queue.add(inputs, outdir, look)
        except (TsswError, ValueError) as exc:
            self.notify("Cannot queue", str(exc))
            return []

    def save_preset_dialog(self, path: str | None = None) -> bool:
        """Save the current mode, parameters, method, alpha and beta as a preset file."""
        look = self._look()
        if look is None:
            return False
        if not isinstance(path, str):  # from the menu (Qt passes ``checked``)
            path, _ = QFileDialog.getSaveFileName(self, "Save preset", "", "Preset (*.json)")
        if not path:
            return False
        if not path.lower().endswith(".json"):
            path += ".json"
        name = os.path.splitext(os.path.basename(path))[0]
        try:
            presets.save(current_preset(self.project, name), path)
        except (TsswError, ValueError) as exc:
            self.notify("Cannot save the preset", str(exc))
            return False
        self.statusBar().showMessage(f"preset saved: {path}", 6000)
        return True
