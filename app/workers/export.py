"""Export: the edited video (whole clip or in/out range, audio kept) through
``tssw.pipeline.render`` on a worker, with progress, time left and cancel; and the
landmarks (with hand edits and forehead points) as the engine's JSON.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time

import numpy as np
from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtWidgets import QFileDialog, QMessageBox, QProgressDialog
from superqt.utils import thread_worker

from app.workers.engine import clip_forehead, mode_kwargs
from tssw.errors import Cancelled, TsswError


def landmark_sequence(project, spec):
    """The project's landmarks as a ``tssw.landmarks.sequence.LandmarkSequence``."""
    from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity

    info = project.info
    forehead = clip_forehead(spec.points, spec.forehead_anchors)
    corrected = np.zeros(project.frame_count, bool)
    corrected[project.corrected_frames()] = True
    return LandmarkSequence(
        video=VideoIdentity.from_info(info, info.path),
        points=np.array(spec.points),
        confidence=np.nan_to_num(project.confidence, nan=0.0),
        forehead=forehead,
        corrected=corrected,
        meta={"tool": "tssw-studio"},
        forehead_anchors=sorted(int(t) for t in spec.forehead_anchors),
    )


def _render(path, out, spec, seq, frame_range, emitter, cancel):
    """Worker body: write the landmarks to a temporary file and render with them."""
    from tssw.landmarks import io
    from tssw.pipeline import render

    fd, tmp = tempfile.mkstemp(suffix=".json", prefix="tssw-studio-landmarks-")
    os.close(fd)
    try:
        io.save_json(seq, tmp)
        return render(
            path, out, spec.mode, mode_kwargs(spec.mode, dict(spec.mode_params)),
            landmarks=tmp, method=spec.method, alpha=spec.alpha, beta=spec.beta,
            frame_range=frame_range, progress=emitter.progress.emit, cancel=cancel,
        )  # fmt: skip
    finally:
        os.unlink(tmp)


class Export(QObject):
    """One running export. ``finished(ok, text)`` fires once, on the GUI thread."""

    progress = Signal(int, int)
    finished = Signal(bool, str)

    def __init__(self, window, out: str, frame_range: tuple[int, int]) -> None:
        super().__init__(window)
        p = window.project
        spec = window.session.spec()
        if spec is None:
            raise TsswError("the landmarks are not analysed yet")
        mode_kwargs(spec.mode, dict(spec.mode_params))  # a missing template: say so now
        self.out, self.cancel, self.started = out, threading.Event(), time.perf_counter()
        self.result: dict | None = None
        seq = landmark_sequence(p, spec)
        worker = thread_worker(_render, start_thread=False)(
            p.info.path, out, spec, seq, frame_range, self, self.cancel
        )
        worker.returned.connect(self._done)
        worker.errored.connect(self._failed)
        self.worker = worker
        worker.start()

    def eta(self, done: int, total: int) -> float:
        """Seconds left at the rate so far (NaN before the first frame)."""
        if done <= 0:
            return float("nan")
        return (time.perf_counter() - self.started) / done * (total - done)

    def _done(self, stats: dict) -> None:
        self.result = stats
        self.finished.emit(True, f"{stats['frames']} frames written to {self.out} "
                                 f"({stats['fps']:.1f} fps)")  # fmt: skip

    def _failed(self, exc: Exception) -> None:
        if isinstance(exc, Cancelled):
            self.finished.emit(False, "export cancelled; nothing was written")
        else:
            self.finished.emit(False, str(exc))


def export_dialog(window) -> Export | None:
    p = window.project
    if p.info is None:
        return None
    use_range = (p.in_point, p.out_point) != (0, p.frame_count - 1)
    if use_range and not window.quiet:
        answer = QMessageBox.question(
            window, "Export", f"Export only the in/out range {p.in_point}-{p.out_point}?"
        )
        use_range = answer == QMessageBox.StandardButton.Yes
    base = os.path.splitext(p.info.path)[0] + "_edited.mp4"
    out, _ = QFileDialog.getSaveFileName(window, "Export video", base, "MP4 video (*.mp4)")
    if not out:
        return None
    frames = (p.in_point, p.out_point + 1) if use_range else (0, p.frame_count)
    return start_export(window, out, frames)


def start_export(window, out: str, frame_range: tuple[int, int]) -> Export | None:
    """Start exporting frames ``a <= t < b`` to ``out`` with a progress dialog."""
    try:
        job = Export(window, out, frame_range)
    except (TsswError, ValueError) as exc:
        window.notify("Cannot export", str(exc))
        return None
    total = frame_range[1] - frame_range[0]
    dialog = QProgressDialog("Exporting...", "Cancel", 0, total, window)
    dialog.setWindowModality(Qt.WindowModality.WindowModal)
    dialog.setMinimumDuration(300)
    dialog.canceled.connect(job.cancel.set)

    def on_progress(done, n):
        left = job.eta(done, n)
        eta = "" if not np.isfinite(left) else f" · {int(left) // 60}:{int(left) % 60:02d} left"
        dialog.setLabelText(f"frame {done} / {n}{eta}")
        dialog.setValue(done)

    job.progress.connect(on_progress)
    job.finished.connect(lambda ok, text: (dialog.reset(), dialog.close()))
    job.finished.connect(
        lambda ok, text: (
            window.statusBar().showMessage(text, 10000) if ok else window.notify("Export", text)
        )
    )
    window.export_job = job
    return job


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
