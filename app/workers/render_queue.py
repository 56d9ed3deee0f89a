"""The editor's render queue: clips rendered in the background by the batch code.

Each entry is one :class:`tssw.batch.Job` (a clip, an output, the look as a preset). A
runner thread renders the entries one after another through :func:`tssw.batch.run_batch`
on a one-process :class:`tssw.batch_executors.LocalPool` (the render runs in its own
process, so the editor stays responsive), so the queue behaves exactly like ``tssw batch``:
an existing output is skipped, a failing clip keeps its one-line reason, a cancelled one
leaves no file. ``changed(row)`` fires (on the GUI thread) whenever an entry's status or
progress moves.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time

from PySide6.QtCore import QObject, Signal

from app.workers.engine import mode_kwargs
from tssw import presets

PENDING, RUNNING = "pending", "running"


def current_preset(project, name: str | None = None) -> presets.Preset:
    """The project's look (mode, its parameters, method, alpha, beta) as a preset;
    ValueError or PresetError (one line) when the mode lacks an input file."""
    mode = project.mode
    doc = {"format": presets.FORMAT, "version": presets.VERSION, "mode": mode,
           "params": mode_kwargs(mode, project.mode_params[mode]), "method": project.method,
           "alpha": float(project.alpha), "beta": float(project.beta)}  # fmt: skip
    doc["params"] = {k: v for k, v in doc["params"].items() if v is not None}
    if name:
        doc["name"] = name
    return presets.from_dict(doc, source="the editor's settings")


@dataclasses.dataclass
class Entry:
    """One queued clip: its job, status (pending, running, done, skipped, failed,
    cancelled), frames done of total, the report entry once finished."""

    job: object
    status: str = PENDING
    done: int = 0
    total: int = 0
    result: dict | None = None
    cancel: threading.Event = dataclasses.field(default_factory=threading.Event)
    cleanup: str | None = None  # a landmarks file written for this job

    @property
    def reason(self) -> str:
        return (self.result or {}).get("reason", "")


class RenderQueue(QObject):
    """Queued renders, run one at a time on a background thread."""

    added = Signal(int)
    changed = Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.entries: list[Entry] = []
        self._lock = threading.Condition()
        self._thread: threading.Thread | None = None
        self._closing = False
        self._pool = None

    # ---- adding and cancelling -----------------------------------------------------
    def add(self, inputs, outdir, look: presets.Preset, *, frame_range=None, landmarks=None,
            cleanup=None) -> list[int]:  # fmt: skip
        """Queue the clips of ``inputs`` (files, folders, globs) into ``outdir``; returns
        the new rows. Raises BatchError for inputs that cannot be planned."""
        from tssw.batch import plan

        jobs = plan(list(inputs), outdir, look, frame_range=frame_range)
        rows = []
        with self._lock:
            for job in jobs:
                job = dataclasses.replace(job, index=len(self.entries), landmarks=landmarks)
                self.entries.append(Entry(job, cleanup=cleanup))
                rows.append(len(self.entries) - 1)
            self._lock.notify_all()
        for row in rows:
            self.added.emit(row)
        self._ensure_runner()
        return rows

    def cancel(self, row: int) -> None:
        """Cancel entry ``row``: a pending one never starts, a running one stops (no file)."""
        e = self.entries[row]
        e.cancel.set()
        with self._lock:
            if e.status == PENDING:
                e.status = "cancelled"
                e.result = {"reason": "cancelled before it started"}
        self.changed.emit(row)

    def busy(self) -> bool:
        return any(e.status in (PENDING, RUNNING) for e in self.entries)

    # ---- the runner ----------------------------------------------------------------
    def _ensure_runner(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._run, name="tssw-queue", daemon=True)
            self._thread.start()

    def _next(self):
        with self._lock:
            while not self._closing:
                for row, e in enumerate(self.entries):
                    if e.status == PENDING:
                        e.status = RUNNING
                        return row, e
                self._lock.wait(0.5)
            return None

    def _run(self) -> None:
        from tssw.batch import run_batch
        from tssw.batch_executors import LocalPool

        while True:
            item = self._next()
            if item is None:
                return
            row, e = item
            self.changed.emit(row)
            if self._pool is None:
                self._pool = LocalPool(1)

            def on_event(ev, row=row, e=e):
                if ev[0] == "frames":
                    e.done, e.total = ev[2], ev[3]
                    self.changed.emit(row)

            try:
                report = run_batch([e.job], os.path.dirname(e.job.output), self._pool,
                                   on_event=on_event, cancel=e.cancel, write=False)  # fmt: skip
                e.result = report["clips"][0]
            except Exception as exc:  # the pool itself failed: say so on the entry
                e.result = {"reason": f"{type(exc).__name__}: {exc}"}
                e.result["status"] = "failed"
            e.status = e.result["status"]
            if e.cleanup and not any(
                x.cleanup == e.cleanup and x.status in (PENDING, RUNNING) for x in self.entries
            ):
                try:
                    os.unlink(e.cleanup)
                except OSError:
                    pass
            self.changed.emit(row)

    def shutdown(self, timeout: float = 30.0) -> None:
        """Cancel everything and stop the runner and its worker process."""
        with self._lock:
            self._closing = True
            self._lock.notify_all()
        for e in self.entries:
            e.cancel.set()
        if self._thread is not None:
            deadline = time.monotonic() + timeout
            self._thread.join(max(0.0, deadline - time.monotonic()))
            self._thread = None
        if self._pool is not None:
            self._pool.close()
            self._pool = None
