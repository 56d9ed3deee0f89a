"""Export: the edited video (whole clip or in/out range, audio kept; quality and size
chosen, the last settings remembered) through ``tssw.pipeline.render`` in the background:
progress, time left and Cancel in the status bar while the editor stays usable, a dialog
with "Open folder" at the end. Also the landmarks (with hand edits and forehead points) as
the engine's JSON, and the per-frame measurements.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np
from PySide6.QtCore import QObject, QUrl, Signal
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import QFileDialog, QMessageBox
from superqt.utils import thread_worker

from app.project import files
from app.views.export_dialog import ExportDialog, ExportProgress, load_settings, save_settings
from app.workers.engine import mode_kwargs, spec_sequence
from tssw.errors import Cancelled, TsswError


def landmark_sequence(project, spec):
    """The project's landmarks as a ``tssw.landmarks.sequence.LandmarkSequence`` (with the
    confidences and cuts the spec carries, and the clip's hash, for a landmarks file)."""
    return spec_sequence(project.info, spec)


def _render(info, out, spec, frame_range, emitter, cancel, crf, output_size):
    """Worker body: the render runs in a child process (see ``export_process``)."""
    from app.workers.export_process import run_export

    job = {"info": info, "spec": spec, "out": out, "frame_range": frame_range, "crf": crf,
           "output_size": output_size}  # fmt: skip
    return run_export(job, emitter.report, cancel)


class Export(QObject):
    """One running export. ``finished(ok, text)`` fires once, on the GUI thread.

    ``progress(done, total)`` is emitted at most every 100 ms (and for the last frame):
    a signal per frame would queue hundreds of GUI-thread wake-ups a second.
    """

    progress = Signal(int, int)
    finished = Signal(bool, str)

    def __init__(self, window, out: str, frame_range: tuple[int, int], crf: int = 18,
                 output_size: tuple[int, int] | None = None) -> None:  # fmt: skip
        super().__init__(window)
        p = window.project
        spec = window.session.spec()
        if spec is None:
            raise TsswError("the landmarks are not analysed yet")
        mode_kwargs(spec.mode, dict(spec.mode_params))  # a missing template: say so now
        self.out, self.cancel, self.started = out, threading.Event(), time.perf_counter()
        self.frame_range = frame_range
        self.result: dict | None = None
        self.ended = False  # finished was emitted
        self._last_report = 0.0
        # The spec carries the track (confidences, cuts, corrections): the export renders
        # what the preview and the render cache show, as `tssw render` would.
        # errors reach the user through _failed (a cancel included), not re-raised in Qt
        worker = thread_worker(_render, start_thread=False, ignore_errors=True)(
            p.info, out, spec, frame_range, self, self.cancel, int(crf), output_size
        )
        worker.returned.connect(self._done)
        worker.errored.connect(self._failed)
        self.worker = worker
        worker.start()

    def report(self, done: int, total: int) -> None:
        """Called by the render on the worker thread after each frame."""
        now = time.perf_counter()
        if done == total or now - self._last_report >= 0.1:
            self._last_report = now
            self.progress.emit(done, total)

    def eta(self, done: int, total: int) -> float:
        """Seconds left at the rate so far (NaN before the first frame)."""
        if done <= 0:
            return float("nan")
        return (time.perf_counter() - self.started) / done * (total - done)

    def _done(self, stats: dict) -> None:
        from tssw.pipeline import track_line

        self.result = stats
        text = f"{stats['frames']} frames written to {self.out} ({stats['fps']:.1f} fps)"
        if stats.get("track"):  # as `tssw render` reports it
            text += f"\n{track_line(stats['track'])}"
        if stats.get("guard_note"):
            text += f"\nfold guard: {stats['guard_note']}"
        for note in stats.get("warnings") or ():
            text += f"\nwarning: {note}"
        self.finished.emit(True, text)

    def _failed(self, exc: Exception) -> None:
        if isinstance(exc, Cancelled):
            self.finished.emit(False, "export cancelled; nothing was written")
        else:
            self.finished.emit(False, str(exc))


def _default_path(window, store) -> str:
    info = window.project.info
    name = os.path.basename(os.path.splitext(info.path)[0]) + "_edited.mp4"
    folder = store.value("export/folder")
    if not (isinstance(folder, str) and os.path.isdir(folder)):
        folder = os.path.dirname(os.path.abspath(info.path))
    return os.path.join(folder, name)


def export_dialog(window) -> ExportDialog | None:
    """Open the export settings (the last ones remembered); Export starts it in the
    background, Cancel does nothing. Returns the (open, window-modal) dialog."""
    p = window.project
    if p.info is None:
        return None
    if running_export(window) is not None:
        window.notify("Export", "an export is already running (cancel it in the status bar)")
        return None
    store = files.settings()
    settings = load_settings(store)
    settings.path = _default_path(window, store)
    has_range = (p.in_point, p.out_point) != (0, p.frame_count - 1)
    in_out = (p.in_point, p.out_point) if has_range else None
    dialog = ExportDialog(window, settings, (p.info.width, p.info.height), in_out,
                          p.frame_count)  # fmt: skip

    def accepted() -> None:
        s = dialog.settings()
        if not s.path:
            window.notify("Cannot export", "no output file was given")
            return
        if not s.path.lower().endswith(".mp4"):
            s.path += ".mp4"
        if os.path.exists(s.path) and not window.quiet:
            answer = QMessageBox.question(
                window, "Export", f"{os.path.basename(s.path)} exists. Replace it?",
                QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.Cancel,
            )  # fmt: skip
            if answer != QMessageBox.StandardButton.Yes:
                return
        save_settings(store, s)
        frames = (p.in_point, p.out_point + 1) if s.use_range and in_out else (0, p.frame_count)
        start_export(window, s.path, frames, s.crf, s.size(p.info.width, p.info.height))

    dialog.accepted.connect(accepted)
    dialog.open()
    window.export_settings_dialog = dialog
    return dialog


def running_export(window):
    job = getattr(window, "export_job", None)
    return job if job is not None and not job.ended else None


def start_export(window, out: str, frame_range: tuple[int, int], crf: int = 18,
                 output_size: tuple[int, int] | None = None) -> Export | None:  # fmt: skip
    """Export frames ``a <= t < b`` to ``out`` in the background: progress and Cancel in
    the status bar, the editor stays usable; a dialog (with "Open folder") at the end."""
    try:
        job = Export(window, out, frame_range, crf, output_size)
    except (TsswError, ValueError) as exc:
        window.notify("Cannot export", str(exc))
        return None
    total = frame_range[1] - frame_range[0]
    widget = ExportProgress()
    widget.show_progress(0, total, float("nan"))
    widget.cancel.clicked.connect(job.cancel.set)
    widget.cancel.clicked.connect(lambda: widget.label.setText("cancelling export..."))
    window.statusBar().addPermanentWidget(widget)
    job.progress.connect(lambda done, n: widget.show_progress(done, n, job.eta(done, n)))

    def ended(ok: bool, text: str) -> None:
        job.ended = True
        window.session.set_exporting(False)
        window.statusBar().removeWidget(widget)
        widget.deleteLater()
        if ok:
            export_finished(window, out, text)
        else:
            window.notify("Export", text)

    job.finished.connect(ended)
    window.session.set_exporting(True)
    window.export_job = job
    return job


def export_finished(window, out: str, text: str) -> None:
    """Say the export is done, with a button that opens the folder holding the file."""
    window.statusBar().showMessage(text.replace("\n", "; "), 10000)
    if window.quiet:
        window.messages.append(("Export finished", text))
        return
    box = QMessageBox(QMessageBox.Icon.Information, "Export finished", text,
                      QMessageBox.StandardButton.Ok, window)  # fmt: skip
    folder = box.addButton("Open folder", QMessageBox.ButtonRole.ActionRole)
    folder.clicked.connect(
        lambda: QDesktopServices.openUrl(QUrl.fromLocalFile(os.path.dirname(os.path.abspath(out))))
    )
    box.open()
    window.export_done_box = box


def export_landmarks_dialog(window) -> None:
    spec = window.session.spec()
    if spec is None:
        window.notify("Cannot export landmarks", "the landmarks are not analysed yet")
        return
    out, _ = QFileDialog.getSaveFileName(window, "Export landmarks", "", "JSON (*.json)")
    if out:
        from tssw.landmarks import io

        try:
            io.save_json(landmark_sequence(window.project, spec), out)
        except (TsswError, OSError) as exc:
            window.notify("Cannot export landmarks", str(exc))


def measurements(window) -> dict:
    """The editor's per-frame measurements of the clip, ready for ``json.dump``.

    The curves under the timeline (landmark speed, warp jitter, fit residual, CG iterations)
    with the clip and the solver settings they were measured with; NaN (not computed yet)
    is written as null.
    """
    p = window.project
    info = p.info
    curves = {
        name: [None if not np.isfinite(v) else float(v) for v in np.asarray(values, float)]
        for name, values in window.curves.values.items()
    }
    return {
        "format": "tssw-studio-measurements",
        "version": 1,
        "clip": None if info is None else str(info.path),
        "frame_count": None if info is None else int(info.frame_count),
        "fps": None if info is None else str(info.fps),
        "mode": p.mode,
        "alpha": float(p.alpha),
        "beta": float(p.beta),
        "method": p.method,
        "curves": curves,
    }


def write_measurements(window, path) -> None:
    """Write :func:`measurements` to ``path`` (a temporary name renamed at the end)."""
    import json

    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(measurements(window), f, indent=1)
    os.replace(tmp, path)


def export_measurements_dialog(window) -> None:
    if window.project.info is None:
        window.notify("Cannot export measurements", "no clip is open")
        return
    out, _ = QFileDialog.getSaveFileName(window, "Export measurements", "", "JSON (*.json)")
    if out:
        try:
            write_measurements(window, out)
        except OSError as exc:
            window.notify("Cannot export measurements", str(exc))
