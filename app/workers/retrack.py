"""Landmark drag re-tracking: after a drag on frame ``k``, later frames follow through the
tracker (``FaceTracker.follow`` on a worker) up to the next hand-corrected frame.

A new drag abandons a running re-track; the results join the drag's undo step
(:func:`app.project.undo.add_retracked`), so one undo restores every frame the drag changed.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal

from app.project import undo
from app.workers import analysis
from app.workers.threads import start_generator, wait_for


class Retracker(QObject):
    """Signals
    -------
    progress(int, int) : (done, total) frames re-tracked.
    finished(int, int) : frames ``[a, b)`` were re-tracked and applied (``a == b`` when
        nothing was applied: the fit failed at once, or the drag was undone meanwhile).
    """

    progress = Signal(int, int)
    finished = Signal(int, int)

    def __init__(self, session) -> None:
        super().__init__(session)
        self.session = session
        self.worker = None
        self._serial = 0

    @property
    def running(self) -> bool:
        return self.worker is not None

    def start(self, command: undo.DragEdit) -> bool:
        """Re-track the frames after ``command``'s drag; False when there is nothing to do
        (analysis still running, no later frame before the next correction, points
        incomplete)."""
        self.abandon()
        s, p = self.session, self.session.project
        k, points = command.t, command.after
        if p.info is None or s.analysis_worker is not None or points is None:
            return False
        if not np.isfinite(points).all():
            return False
        later = [t for t in p.landmark_edits if t > k]
        stop = min(later) if later else p.frame_count
        if stop <= k + 1:
            return False
        self._serial += 1
        serial = self._serial
        self.worker = start_generator(
            analysis.retrack,
            p.info.path,
            k,
            stop,
            np.array(points, float),
            float(p.info.fps),
            on_yield=lambda item: self._on_item(serial, command, item),
            on_error=lambda exc: self._failed(serial, exc),
            on_done=lambda: self._done(serial),
        )
        return True

    def abandon(self) -> None:
        """Drop a running re-track without waiting (it stops at its next frame)."""
        self._serial += 1
        if self.worker is not None:
            self.worker.quit()
            self.worker = None

    def stop(self) -> None:
        """Stop a running re-track and wait for its thread (shutdown, new clip)."""
        worker = self.worker
        self.abandon()
        if worker is not None:
            wait_for(worker)

    def _on_item(self, serial: int, command, item) -> None:
        if serial != self._serial:
            return
        if item[0] == "progress":
            self.progress.emit(item[1], item[2])
            return
        _, start, points, conf = item
        ok = undo.add_retracked(self.session.undo, command, start, points, conf)
        self.finished.emit(start, start + len(points) if ok else start)

    def _failed(self, serial: int, exc: Exception) -> None:
        if serial == self._serial:
            self.session.status.emit(f"landmark re-tracking failed: {exc}")
            self.finished.emit(0, 0)

    def _done(self, serial: int) -> None:
        if serial == self._serial:
            self.worker = None
