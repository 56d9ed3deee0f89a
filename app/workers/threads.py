"""Background work: frames and previews (newest request wins), analyses, export.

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


class SharedFrames:
    """The frame worker's newest frames, for the preview worker: the preview of frame ``t``
    waits for the frame being decoded instead of decoding it a second time (on a long GOP
    a random frame can cost 100 ms of decoding, and both workers share two cores)."""

    def __init__(self, keep: int = 4) -> None:
        self._cond = threading.Condition()
        self._frames: dict[int, object] = {}
        self._pending = -1
        self._keep = keep

    def decoding(self, t: int) -> None:
        with self._cond:
            self._pending = t

    def publish(self, t: int, frame) -> None:
        with self._cond:
            self._frames[t] = frame
            while len(self._frames) > self._keep:
                del self._frames[next(iter(self._frames))]
            if self._pending == t:
                self._pending = -1
            self._cond.notify_all()

    def get(self, t: int, timeout: float = 1.0):
        """Frame ``t`` if the frame worker has it or is decoding it (waits), else None."""
        with self._cond:
            self._cond.wait_for(lambda: t in self._frames or self._pending != t, timeout)
            return self._frames.get(t)


class FrameSource:
    """The frame worker's reader, replaceable while it runs (by a scrub proxy).

    ``prefetch`` frames after each request are decoded while no newer request waits, into
    the reader's cache: a decoded-frame cache around the playhead for readers whose random
    access is slow (a long GOP before its proxy is ready)."""

    def __init__(self, reader, prefetch: int = 0) -> None:
        self.reader, self.prefetch = reader, prefetch
        self._next = None
        self._lock = threading.Lock()

    def swap(self, reader, prefetch: int = 0) -> None:
        with self._lock:
            if self._next is not None:
                self._next[0].close()
            self._next = (reader, prefetch)

    def current(self):
        with self._lock:
            if self._next is not None:
                self.reader.close()
                (self.reader, self.prefetch), self._next = self._next, None
            return self.reader

    def close(self) -> None:
        with self._lock:
            if self._next is not None:
                self._next[0].close()
                self._next = None
        self.reader.close()


def _frame_loop(slot: LatestSlot, source: FrameSource, shared: SharedFrames):
    """Worker body: decode the newest requested frame and yield it. Its own reader and
    thread, so a scrub never waits behind a preview being computed."""
    try:
        while True:
            request, serial = slot.take()
            if request is _SHUTDOWN:
                return
            shared.decoding(request.t)
            reader = source.current()
            try:
                frame = reader.frame(request.t)
            except (TsswError, IndexError) as exc:
                shared.publish(-1, None)  # nothing to wait for
                yield ("error", request, str(exc))
                continue
            shared.publish(request.t, frame)
            yield ("frame", request, frame)
            n = reader.info.frame_count
            for t in range(request.t + 1, min(request.t + 1 + source.prefetch, n)):
                if slot.newer_than(serial):
                    break
                try:
                    reader.frame(t)  # decoding forward is cheap; it stays in the cache
                except (TsswError, IndexError):
                    break
    finally:
        source.close()  # the worker owns its reader


def _preview_loop(slot: LatestSlot, computer):
    """Worker body: the preview stages of ``computer.plan`` (fast, then full warm-up) for
    the newest request, each skipped when a newer request came."""
    try:
        while True:
            request, serial = slot.take()
            if request is _SHUTDOWN:
                return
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
    """Owns the frame and preview workers; ``request`` may be called as often as the user
    moves. Each worker has its own reader and mailbox (newest request wins), so the raw
    frame shows at once and the edited preview follows.

    Signals
    -------
    frame_ready(request, frame) : the original frame for ``request.t`` ((H, W, 3) BGR).
    preview_ready(request, result) : the computed preview (see ``app.workers.engine.PreviewResult``).
    failed(str) : an engine error for one request (shown in the status bar).
    crashed(str) : an unexpected error: a worker stopped (shown in a message box).
    """

    frame_ready = Signal(object, object)
    preview_ready = Signal(object, object)
    failed = Signal(str)
    crashed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._slots: list[LatestSlot] = []
        self._workers: list[GeneratorWorker] = []

    @property
    def running(self) -> bool:
        return bool(self._workers)

    def start(self, computer, reader, prefetch: int = 0) -> None:
        """Start the workers: ``reader.frame`` answers frame fetches, ``computer.preview``
        the previews (the computer has its own reader). Both are closed on ``stop``."""
        self.stop()
        self._slots = [LatestSlot(), LatestSlot()]
        self._shared = shared = SharedFrames()
        computer.shared_frames = shared
        self._computer = computer
        self.frames = FrameSource(reader, prefetch)
        bodies = ((_frame_loop, self.frames, shared), (_preview_loop, computer))
        for slot, (body, *args) in zip(self._slots, bodies, strict=True):
            worker = GeneratorWorker(body, slot, *args)
            worker.yielded.connect(self._on_yield)
            worker.errored.connect(lambda exc: self.crashed.emit(f"{type(exc).__name__}: {exc}"))
            self._workers.append(worker)
            worker.start()

    def use_proxy(self, reader) -> None:
        """Show frames from ``reader`` (a scrub proxy of the clip) from now on. The paused
        preview is computed on the frame shown (the proxy's, ~1 grey level from the clip's):
        decoding the clip's long GOP again for each scrub frame would take the cores the
        scrub needs. The render cache and the export read the clip itself."""
        if self._slots:
            self.frames.swap(reader)
        else:
            reader.close()

    def request_preview(self, request) -> None:
        """Compute the preview of ``request`` without fetching its frame again."""
        if self._slots:
            self._slots[1].put(request)

    def request(self, request) -> None:
        if self._slots:
            # Marked before either worker wakes, so the preview waits for this frame.
            self._shared.decoding(request.t)
        for slot in self._slots:
            slot.put(request)

    def stop(self, timeout_ms: int = 5000) -> None:
        """Stop the workers and wait for their threads to finish."""
        workers, slots = self._workers, self._slots
        self._workers, self._slots = [], []
        for worker, slot in zip(workers, slots, strict=True):
            worker.yielded.disconnect(self._on_yield)
            slot.put(_SHUTDOWN)
        for worker in workers:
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
    # With a handler the error is the handler's to report; superqt would also re-raise it
    # in the Qt event loop (a traceback, and a test failure) unless told not to.
    worker = thread_worker(func, start_thread=False, ignore_errors=on_error is not None)(*args)
    if on_yield is not None:
        worker.yielded.connect(on_yield)
    if on_error is not None:
        worker.errored.connect(on_error)
    if on_done is not None:
        worker.finished.connect(on_done)
    worker.start()
    return worker
