"""Where a batch runs: a local process pool, or tasks on a Dask distributed cluster.

Both executors have the same small interface: ``run(jobs, overwrite, on_event, cancel)``
returns one report entry per :class:`tssw.batch.Job` (each clip rendered by
:func:`tssw.batch.run_job` in a worker), ``map(fn, argument tuples)`` runs small helper
tasks (the shot-cut search of :mod:`tssw.batch_split`), ``slots()`` says how many clips run
at once, and both are context managers that keep their workers (or client) between batches.
Worker events ``("start" | "frames", index, done, total)`` flow back to ``on_event``; a
cancel reaches running clips through a shared event, so they stop without leaving a file.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import queue
import signal
import socket
import sys
import time
import uuid
from collections.abc import Callable

from tssw.batch import BatchError, Job, _one_line, _stub, run_job


class _Throttled:
    """Forward ``(done, total)`` at most every ``interval`` s (and the last one)."""

    def __init__(self, send: Callable, interval: float = 0.25):
        self.send, self.interval, self.last = send, interval, 0.0

    def __call__(self, done, total):
        now = time.monotonic()
        if now - self.last >= self.interval or done == total:
            self.last = now
            self.send(done, total)


#: Free heap a worker keeps before giving it back to the system (glibc M_TRIM_THRESHOLD).
#: Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, so the heap's top was
#: trimmed after each frame's buffers were freed and paged in again for the next frame:
#: 220,000 page faults per 600 frames (8 GRID clips) against 500 in a pool worker, whose
#: glibc raises the threshold itself. 8 MiB already brought them down to 450 here.
HEAP_KEEP = 32 << 20
_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameter
_SET_UP: list = []


def usable_cores() -> int:
    """The CPUs this process may run on: its affinity (``taskset``, a container's or a
    render farm's cpuset), not every core of the machine; ``os.cpu_count()`` where the
    system has no affinity call."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def worker_setup(cv_threads: int) -> None:
    """The same render settings in every worker of either executor: one BLAS thread,
    ``cv_threads`` OpenCV threads, as many per decoder and encoder
    (:mod:`tssw.video.codec_threads`; the codecs' own when the worker has every core) and
    :data:`HEAP_KEEP` (glibc only; once per process)."""
    import cv2
    from threadpoolctl import threadpool_limits

    from tssw.video.codec_threads import set_codec_threads

    cv2.setNumThreads(int(cv_threads))
    set_codec_threads(None if cv_threads >= usable_cores() else cv_threads)
    if _SET_UP:
        return
    _SET_UP.append(True)
    threadpool_limits(1, user_api="blas")
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            libc.mallopt(_M_TRIM_THRESHOLD, HEAP_KEEP)
        except (OSError, AttributeError):  # musl and others have no mallopt
            pass


# ---- local process pool ----------------------------------------------------------------
_POOL: dict = {}


def _pool_init(events, cancel, cv_threads: int) -> None:
    # Ctrl-C reaches the whole process group: only the parent handles it (and sets cancel);
    # a SIGTERM to a worker stops its clip cleanly the same way.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: cancel.set())
    worker_setup(cv_threads)
    _POOL.update(events=events, cancel=cancel)


def _pool_task(job: Job, overwrite: bool, busy: int = 0) -> dict:
    if busy:  # fewer clips than workers: each one gets their cores
        worker_setup(max(1, usable_cores() // busy))
    events = _POOL["events"]
    events.put(("start", job.index, None, None))
    send = _Throttled(lambda d, t: events.put(("frames", job.index, d, t)))
    entry = run_job(job, overwrite=overwrite, progress=send, cancel=_POOL["cancel"])
    return {**entry, "threads": _threads_used()}


def _threads_used() -> dict:
    """The worker's thread settings for the report entry (codecs: "auto" = their own)."""
    import cv2

    from tssw.video.codec_threads import codec_threads

    return {"opencv": cv2.getNumThreads(), "codecs": codec_threads() or "auto"}


class LocalPool:
    """Clips in parallel on this machine: ``workers`` processes (default one per usable
    core, :func:`usable_cores`), each with one BLAS thread and ``cores // workers`` OpenCV
    threads."""

    def __init__(self, workers: int | None = None):
        cores = usable_cores()
        self.workers = int(workers) if workers else cores
        if self.workers < 1:
            raise BatchError(f"--workers must be 1 or more, got {workers}")
        self.cv_threads = max(1, cores // self.workers)
        self.name = f"local process pool, {self.workers} worker(s)"
        self._pool = None

    def start(self) -> None:
        """Start the worker processes now (else the first :meth:`run` does); they are kept
        until :meth:`close`, so a queue of batches pays their start-up once."""
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            ctx = mp.get_context("spawn")  # safe beside threads (the editor, a Dask client)
            self._events, self._stop = ctx.Queue(), ctx.Event()
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=ctx, initializer=_pool_init,
                initargs=(self._events, self._stop, self.cv_threads),
            )  # fmt: skip
            for f in [self._pool.submit(warm_up) for _ in range(self.workers)]:
                f.result()

    def slots(self) -> int:
        """How many clips run at once."""
        return self.workers

    def close(self) -> None:
        """Stop the worker processes."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._events.close()
            self._events.join_thread()
            self._events = self._stop = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def map(self, fn, items) -> list:
        """``[fn(*args) for args in items]`` on the workers (exceptions propagate)."""
        self.start()
        return [f.result() for f in [self._pool.submit(fn, *args) for args in items]]

    def run(self, jobs, overwrite, on_event, cancel) -> list[dict]:
        own = self._pool is None
        self.start()
        self._stop.clear()
        jobs = list(jobs)
        busy = min(self.workers, len(jobs))  # workers that will render at once
        futures = {self._pool.submit(_pool_task, job, overwrite, busy): job for job in jobs}

        def stop():
            self._stop.set()
            for f in futures:
                f.cancel()

        try:
            return _collect(futures, self._events, on_event, cancel, stop, _future_entry)
        finally:
            if own:
                self.close()


def warm_up() -> int:
    """Import what a render needs (run once per worker so its first clip is not slower)."""
    import tssw.landmarks.io  # noqa: F401
    import tssw.landmarks.pipeline  # noqa: F401
    import tssw.modes.expression  # noqa: F401
    import tssw.pipeline  # noqa: F401
    import tssw.video  # noqa: F401

    return os.getpid()


def _collect(futures: dict, events, on_event, cancel, stop, entry_of) -> list[dict]:
    """Wait for the futures of the jobs, forwarding worker events; ``stop()`` on cancel."""
    results: dict[int, dict] = {}
    stopped = False
    try:
        while len(results) < len(futures):
            if cancel.is_set() and not stopped:
                stopped = True
                stop()
            _drain(events, on_event, timeout=0.1)
            for f, job in futures.items():
                if job.index in results or not f.done():
                    continue
                results[job.index] = entry_of(f, job)
                _drain(events, on_event, timeout=0)
                on_event(("end", job.index, results[job.index], None))
    except BaseException:
        if not stopped:
            stop()
        raise
    return [results[j.index] for j in futures.values()]


def _drain(events, on_event, timeout: float) -> None:
    try:
        item = events.get(timeout=timeout) if timeout else events.get_nowait()
        while True:
            on_event(item)
            item = events.get_nowait()
    except queue.Empty:
        pass


def _future_entry(f, job: Job) -> dict:
    if f.cancelled():
        return _stub(job, "cancelled", "the batch was stopped before this clip started")
    exc = f.exception()
    if exc is not None:  # the worker process died (killed, out of memory)
        return _stub(job, "failed", f"the worker failed: {_one_line(exc)}")
    return f.result()


# ---- Dask distributed -------------------------------------------------------------------
class _DaskCancel:
    """``is_set()`` of a named ``distributed.Event``, asked at most every 0.5 s."""

    def __init__(self, name: str):
        from distributed import Event

        self.event, self.last, self.value = Event(name), 0.0, False

    def is_set(self) -> bool:
        now = time.monotonic()
        if not self.value and now - self.last > 0.5:
            self.last = now
            self.value = bool(self.event.is_set())
        return self.value


def _dask_task(job: Job, overwrite: bool, run_id: str, threads_on_host: dict,
               n_jobs: int = 0) -> dict:  # fmt: skip
    from distributed import get_worker

    worker = get_worker()
    busy = threads_on_host.get(worker.ip) or threads_on_host.get(worker.address) or 1
    busy = min(busy, n_jobs or busy)  # fewer clips than threads: each gets more cores
    worker_setup(max(1, usable_cores() // busy))
    topic = f"tssw-batch-{run_id}"
    name = f"{worker.address} ({socket.gethostname()})"
    worker.log_event(topic, ("start", job.index, None, None))
    send = _Throttled(lambda d, t: worker.log_event(topic, ("frames", job.index, d, t)), 0.5)
    cancel = _DaskCancel(f"tssw-cancel-{run_id}")
    entry = run_job(job, overwrite=overwrite, progress=send, cancel=cancel, worker=name)
    return {**entry, "threads": _threads_used()}


class DaskExecutor:
    """Clips as tasks on a Dask distributed cluster (``tcp://HOST:PORT`` or a Client)."""

    def __init__(self, scheduler):
        self.scheduler = scheduler
        address = scheduler if isinstance(scheduler, str) else scheduler.scheduler.address
        self.name = f"dask cluster at {address}"
        self._kept = None

    def __enter__(self):
        self._kept, _ = self._client()
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close the client this executor opened (a Client passed in is left open)."""
        if self._kept is not None and self._kept is not self.scheduler:
            self._kept.close()
        self._kept = None

    def _client(self):
        try:
            from distributed import Client
        except ImportError:
            raise BatchError("--scheduler needs dask[distributed] installed") from None
        if self._kept is not None:
            return self._kept, False
        if not isinstance(self.scheduler, str):
            return self.scheduler, False
        try:
            return Client(self.scheduler, timeout="10s"), True
        except (OSError, TimeoutError) as exc:
            raise BatchError(
                f"cannot reach the Dask scheduler at {self.scheduler} ({_one_line(exc)})"
            ) from None

    def slots(self) -> int:
        """How many tasks the cluster runs at once (its workers' threads)."""
        client, own = self._client()
        try:
            return max(1, sum(_threads_per_host(client).values()))
        finally:
            if own:
                client.close()

    def map(self, fn, items) -> list:
        """``[fn(*args) for args in items]`` as tasks (exceptions propagate)."""
        client, own = self._client()
        try:
            return client.gather([client.submit(fn, *args, pure=False) for args in items])
        finally:
            if own:
                client.close()

    def run(self, jobs, overwrite, on_event, cancel) -> list[dict]:
        from distributed import Event

        client, own = self._client()
        run_id = uuid.uuid4().hex[:12]
        events: queue.Queue = queue.Queue()
        topic = f"tssw-batch-{run_id}"
        client.subscribe_topic(topic, lambda ev: events.put(ev[1]))
        stop = Event(f"tssw-cancel-{run_id}", client=client)
        jobs = list(jobs)
        cv_threads = _threads_per_host(client)
        try:
            futures = {
                client.submit(_dask_task, job, overwrite, run_id, cv_threads, len(jobs),
                              pure=False, key=f"tssw-{run_id}-{job.index}"): job
                for job in jobs
            }  # fmt: skip
            # running clips stop at their next check, queued ones as they start
            return _collect(futures, events, on_event, cancel, stop.set, _dask_entry)
        finally:
            client.unsubscribe_topic(topic)
            if own:
                client.close()


def _dask_entry(f, job: Job) -> dict:
    if f.status == "error":
        return _stub(job, "failed", f"the task failed: {_one_line(f.exception())}")
    if f.status == "cancelled":
        return _stub(job, "cancelled", "the task was cancelled")
    return f.result()


def _threads_per_host(client) -> dict:
    """OpenCV threads per worker on each host: its cores over the Dask threads it runs."""
    hosts: dict = {}
    for w in client.scheduler_info(n_workers=-1)["workers"].values():
        host = w.get("host")
        hosts[host] = hosts.get(host, 0) + int(w.get("nthreads", 1))
    return hosts


def executor_for(workers=None, scheduler=None):
    """The executor the options ask for (``scheduler`` or ``$TSSW_DASK_SCHEDULER`` wins)."""
    scheduler = scheduler or os.environ.get("TSSW_DASK_SCHEDULER") or None
    return DaskExecutor(scheduler) if scheduler else LocalPool(workers)
