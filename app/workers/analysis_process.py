"""The landmark analysis in a child process, so it never holds the editor's GIL.

The analysis (dlib's detector and shape predictor, the tracker's Python) held the GIL
almost all the time on its worker thread: every Python call of the GUI thread's repaints
and every provisional preview waited for it, hence 100-300 ms GUI stalls while a clip was
analysed and provisional playback at ~4 fps (issue 10); a shorter GIL switch interval
helped those but slowed the analysis by half. Like the export
(:mod:`app.workers.export_process`), the analysis now runs in a spawned child: one per
editor process, started with the first window (it loads dlib there while the window
shows) and reused by every analysis.

:class:`AnalysisJob` is one analysis: :meth:`AnalysisJob.messages` (a worker thread's
generator) yields exactly what :func:`app.workers.analysis.landmark_analysis` yields;
:meth:`AnalysisJob.cancel` stops it at the child's next frame. Jobs run one after another.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import os
import queue
import threading

from tssw.errors import TsswError

_lock = threading.Lock()
_server: _Server | None = None


def _child(requests, results, parent: int) -> None:
    """The child's loop: run requested analyses in order, relaying their messages;
    a ("cancel", job) request stops that job at its next message."""
    from app.workers import analysis, detector

    detector.preload()
    pending, cancelled = [], set()

    def poll(block: bool) -> None:
        while True:
            try:
                request = requests.get(timeout=1.0) if block else requests.get_nowait()
            except queue.Empty:
                return
            if request[0] == "cancel":
                cancelled.add(request[1])
            elif request[0] == "quit":
                pending.append(None)
            else:
                pending.append(request)
            block = False

    while True:
        if not pending:
            poll(block=True)
            if not pending:
                if os.getppid() != parent:
                    return  # the editor died (kill -9): nothing will ask any more
                continue
        request = pending.pop(0)
        if request is None:
            return
        _, job, path, thumb_every, track, cache = request
        os.environ["TSSW_CACHE"] = cache  # app.workers.analysis_cache follows the editor's
        if job in cancelled:
            results.put((job, ("end",)))
            continue
        try:
            for item in analysis.landmark_analysis(path, thumb_every, track):
                results.put((job, item))
                poll(block=False)
                if job in cancelled:
                    break
                if os.getppid() != parent:
                    return  # the editor was killed mid-analysis: no one reads on
        except Exception as exc:  # the editor shows it as one line
            results.put((job, ("failed", f"{type(exc).__name__}: {exc}")))
        results.put((job, ("end",)))
        cancelled.discard(job)


class _Server:
    """The child process and the thread that hands its messages to each job."""

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")  # no fork of a Qt process
        self.requests, self.results = ctx.Queue(), ctx.Queue()
        self.proc = ctx.Process(target=_child, args=(self.requests, self.results, os.getpid()),
                                daemon=True, name="tssw-analysis")  # fmt: skip
        self.proc.start()
        self._inboxes: dict[int, queue.Queue] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        threading.Thread(target=self._route, daemon=True, name="tssw-analysis-route").start()

    def alive(self) -> bool:
        return self.proc.is_alive()

    def _route(self) -> None:
        while True:
            try:
                job, item = self.results.get(timeout=1.0)
            except queue.Empty:
                if not self.proc.is_alive():
                    break
                continue
            except (EOFError, OSError):
                break
            with self._lock:
                inbox = self._inboxes.get(job)
            if inbox is not None:
                inbox.put(item)
        with self._lock:  # the child is gone: every job waiting ends
            for inbox in self._inboxes.values():
                inbox.put(("failed", f"the analysis process stopped (exit {self.proc.exitcode})"))

    def submit(self, path: str, thumb_every, track) -> tuple[int, queue.Queue]:
        job, inbox = next(self._ids), queue.Queue()
        with self._lock:
            self._inboxes[job] = inbox
        from tssw.landmarks.cache import cache_dir

        # the editor's cache folder now (the child was started with the environment then)
        self.requests.put(("run", job, str(path), thumb_every, track, str(cache_dir())))
        return job, inbox

    def cancel(self, job: int) -> None:
        with self._lock:
            self._inboxes.pop(job, None)
        if self.alive():
            self.requests.put(("cancel", job))


def start() -> None:
    """Start the child now (it loads dlib's models, ~1 s); a no-op when it runs."""
    _get()


def stop(timeout: float = 5.0) -> None:
    """End the child (the editor quits) and free its queues; the next job starts another.

    Left to the interpreter's exit, the queues' six semaphores outlived the process and
    Python's resource tracker warned of them as leaked."""
    global _server
    with _lock:
        server, _server = _server, None
    if server is None:
        return
    if server.alive():
        server.requests.put(("quit",))
        server.proc.join(timeout)
        if server.proc.is_alive():
            server.proc.kill()
            server.proc.join()
    for q in (server.requests, server.results):
        q.close()
        q.join_thread()


def _get() -> _Server:
    global _server
    with _lock:
        if _server is None or not _server.alive():
            _server = _Server()
        return _server


class AnalysisJob:
    """One landmark analysis of ``path`` in the child (see the module docstring)."""

    def __init__(self, path: str, thumb_every: int | None = None, track: int | None = None):
        self.args = (str(path), thumb_every, track)
        self._server: _Server | None = None
        self._job = 0
        self._cancelled = threading.Event()

    def messages(self):
        """Generator (a worker's body): the analysis' messages, as
        :func:`app.workers.analysis.landmark_analysis` yields them; TsswError on failure."""
        if self._cancelled.is_set():
            return
        self._server = server = _get()
        self._job, inbox = server.submit(*self.args)
        try:
            while not self._cancelled.is_set():
                try:
                    item = inbox.get(timeout=0.1)
                except queue.Empty:
                    if not server.alive():
                        code = server.proc.exitcode
                        raise TsswError(f"the analysis process stopped (exit {code})") from None
                    continue
                if item[0] == "end":
                    return
                if item[0] == "failed":
                    raise TsswError(item[1])
                yield item
        finally:
            self.cancel()

    def cancel(self) -> None:
        """Stop the analysis (at the child's next frame); its messages are dropped."""
        self._cancelled.set()
        server, self._server = self._server, None
        if server is not None:
            server.cancel(self._job)
