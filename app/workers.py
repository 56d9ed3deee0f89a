"""Background work: preview (newest request wins), landmark analysis, warp analysis, export.

The pattern (napari's layer slicer): the GUI thread snapshots a request, one worker computes
it, stale requests are dropped, and the newest result is applied back on the GUI thread
through a queued signal. All workers are superqt GeneratorWorkers, so they can be aborted
at each yield and their errors reach the GUI thread as a signal instead of vanishing.
"""

from __future__ import annotations

import threading
import time

from PySide6.QtCore import QObject, Signal
from superqt.utils import GeneratorWorker, thread_worker

from tssw.errors import TsswError

_SHUTDOWN = object()


class LatestSlot:
    """A one-element mailbox: ``put`` replaces whatever request is waiting."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item = None
        self.serial = 0  # serial of the newest request put

    def put(self, item) -> None:
        with self._cond:
            self._item = item
            self.serial += 1
            self._cond.notify()

    def take(self):
        """Block until a request is waiting and return it (with its serial)."""
        with self._cond:
            while self._item is None:
                self._cond.wait()
            item, self._item = self._item, None
            return item, self.serial

    def newer_than(self, serial: int) -> bool:
        with self._cond:
            return self.serial > serial


def _preview_loop(slot: LatestSlot, computer):
    """Worker body: fetch the frame and yield it, then the preview stages of
    ``computer.plan`` (fast, then full warm-up), each skipped when a newer request came."""
    try:
        while True:
            request, serial = slot.take()
            if request is _SHUTDOWN:
                return
            try:
                frame = computer.frame(request)
            except TsswError as exc:
                yield ("error", request, str(exc))
                continue
            yield ("frame", request, frame)
            if request.preview is None:
                continue
            for warmup in computer.plan(request):
                if slot.newer_than(serial):
                    break  # a newer request supersedes this preview: skip the work
                try:
                    result = computer.preview(request, warmup)
                except (TsswError, ValueError, OSError) as exc:
                    yield ("error", request, str(exc))
                    break
                yield ("preview", request, result)
    finally:
        computer.close()  # the worker owns the computer's reader


class PreviewService(QObject):
    """Owns the preview worker; ``request`` may be called as often as the user moves.

    Signals
    -------
    frame_ready(request, frame) : the original frame for ``request.t`` ((H, W, 3) BGR).
    preview_ready(request, result) : the computed preview (see ``app.engine.PreviewResult``).
    failed(str) : an engine error for one request (shown in the status bar).
    crashed(str) : an unexpected error: the worker stopped (shown in a message box).
    """

    frame_ready = Signal(object, object)
    preview_ready = Signal(object, object)
    failed = Signal(str)
    crashed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._slot: LatestSlot | None = None
        self._worker: GeneratorWorker | None = None

    @property
    def running(self) -> bool:
        return self._worker is not None

    def start(self, computer) -> None:
        """Start a worker that answers requests with ``computer.frame`` / ``.preview``."""
        self.stop()
        self._slot = LatestSlot()
        worker = GeneratorWorker(_preview_loop, self._slot, computer)
        worker.yielded.connect(self._on_yield)
        worker.errored.connect(lambda exc: self.crashed.emit(f"{type(exc).__name__}: {exc}"))
        self._worker = worker
        worker.start()

    def request(self, request) -> None:
        if self._slot is not None:
            self._slot.put(request)

    def stop(self, timeout_ms: int = 5000) -> None:
        """Stop the worker and wait for its thread to finish."""
        if self._worker is None:
            return
        worker, self._worker = self._worker, None
        worker.yielded.disconnect(self._on_yield)
        self._slot.put(_SHUTDOWN)
        wait_for(worker, timeout_ms)

    def _on_yield(self, item) -> None:
        kind, request, payload = item
        if kind == "frame":
            self.frame_ready.emit(request, payload)
        elif kind == "preview":
            self.preview_ready.emit(request, payload)
        else:
            self.failed.emit(payload)


def wait_for(worker: GeneratorWorker, timeout_ms: int = 5000) -> bool:
    """Block until ``worker`` has finished (used on shutdown and in tests); True if it did.

    Only this worker is waited for: the pool's other threads (the preview loop) keep
    running, so ``QThreadPool.waitForDone`` would be wrong here.
    """
    from PySide6.QtCore import QCoreApplication

    deadline = time.monotonic() + timeout_ms / 1000
    while worker in GeneratorWorker._worker_set and time.monotonic() < deadline:
        # The worker leaves the set through a queued signal: let it be delivered.
        QCoreApplication.processEvents()
        time.sleep(0.002)
    return worker not in GeneratorWorker._worker_set


def start_generator(func, *args, on_yield=None, on_error=None, on_done=None) -> GeneratorWorker:
    """Run generator function ``func(*args)`` on the thread pool with signal handlers."""
    worker = thread_worker(func, start_thread=False)(*args)
    if on_yield is not None:
        worker.yielded.connect(on_yield)
    if on_error is not None:
        worker.errored.connect(on_error)
    if on_done is not None:
        worker.finished.connect(on_done)
    worker.start()
    return worker
