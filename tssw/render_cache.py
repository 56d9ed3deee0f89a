"""Rendered-frame cache: edited frames kept by (frame, parameter fingerprint), rendered ahead.

The editor's playback shows edited frames at the clip's rate only if they were rendered
before the playhead reaches them. :class:`RenderCache` keeps rendered frames, (H, W, 3)
uint8 BGR, in a bounded memory LRU that spills to an optional bounded folder of ``.npy``
files; an entry is keyed by the frame index and a :func:`fingerprint` of everything the
render depends on (mode, its parameters, solver settings, landmarks with edits), so a
parameter change makes the old frames unreachable and :meth:`RenderCache.invalidate`
frees them. :class:`RenderAhead` is a thread that renders the frames after the playhead
(wrapping inside a loop range) that the cache lacks, with any renderer that has
``render(t) -> (H, W, 3) uint8``; the renderer is built on that thread from a factory and
kept while the fingerprint stays. Nothing here knows Qt.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import threading
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

MiB = 1 << 20


def fingerprint(*parts) -> str:
    """A short hex digest of ``parts`` (numbers, strings, tuples, dicts, numpy arrays)."""
    h = hashlib.blake2b(digest_size=12)

    def feed(x) -> None:
        if isinstance(x, np.ndarray):
            h.update(f"nd{x.dtype}{x.shape}".encode())
            h.update(np.ascontiguousarray(x).tobytes())
        elif isinstance(x, dict):
            h.update(b"{")
            for k in sorted(x, key=repr):
                feed(k)
                feed(x[k])
            h.update(b"}")
        elif isinstance(x, list | tuple):
            h.update(b"(")
            for v in x:
                feed(v)
            h.update(b")")
        else:
            h.update(repr(x).encode())

    for p in parts:
        feed(p)
    return h.hexdigest()


class RenderCache:
    """Thread-safe LRU of rendered frames keyed by ``(t, fingerprint)``.

    Parameters
    ----------
    max_bytes : int
        Memory budget; the least recently used frames beyond it move to disk (when
        ``disk_bytes`` > 0) or are dropped.
    disk_bytes : int
        Budget of the disk tier (0: memory only). Frames are ``.npy`` files in a private
        temporary folder removed by :meth:`close`.
    """

    def __init__(self, max_bytes: int = 512 * MiB, disk_bytes: int = 0) -> None:
        self.max_bytes, self.disk_bytes = int(max_bytes), int(disk_bytes)
        self._mem: OrderedDict[tuple[int, str], np.ndarray] = OrderedDict()
        self._disk: OrderedDict[tuple[int, str], tuple[str, int]] = OrderedDict()
        self._mem_bytes = self._disk_used = 0
        self._folder: str | None = None
        self._lock = threading.Lock()
        self.stats = {"hits": 0, "misses": 0, "disk_hits": 0}

    # ---- lookup --------------------------------------------------------------------------
    def get(self, t: int, fp: str) -> np.ndarray | None:
        """The cached frame (read-only array) or None; a disk hit moves back to memory."""
        key = (int(t), fp)
        with self._lock:
            frame = self._mem.get(key)
            if frame is not None:
                self._mem.move_to_end(key)
                self.stats["hits"] += 1
                return frame
            entry = self._disk.pop(key, None)
            if entry is None:
                self.stats["misses"] += 1
                return None
            self._disk_used -= entry[1]
        try:
            frame = np.load(entry[0])
        except (OSError, ValueError):
            return None
        finally:
            _unlink(entry[0])
        frame.setflags(write=False)
        with self._lock:
            self.stats["disk_hits"] += 1
            self._store(key, frame)
        return frame

    def has(self, t: int, fp: str) -> bool:
        key = (int(t), fp)
        with self._lock:
            return key in self._mem or key in self._disk

    def frames(self, fp: str) -> np.ndarray:
        """Sorted (K,) int frame indices cached for ``fp`` (memory or disk)."""
        with self._lock:
            ts = [t for t, f in self._mem if f == fp] + [t for t, f in self._disk if f == fp]
        return np.unique(np.asarray(ts, int))

    def capacity(self, frame_bytes: int) -> int:
        """How many frames of ``frame_bytes`` fit in memory and disk together."""
        return (self.max_bytes + self.disk_bytes) // max(int(frame_bytes), 1)

    @property
    def nbytes(self) -> int:
        return self._mem_bytes

    # ---- update --------------------------------------------------------------------------
    def put(self, t: int, fp: str, frame: np.ndarray) -> None:
        """Keep ``frame`` ((H, W, 3) uint8) for ``(t, fp)``; the array is not copied."""
        frame = np.asarray(frame)
        frame.setflags(write=False)
        with self._lock:
            self._store((int(t), fp), frame)

    def invalidate(self, keep: str | None = None) -> None:
        """Drop every frame whose fingerprint is not ``keep`` (all frames when None)."""
        with self._lock:
            for key in [k for k in self._mem if k[1] != keep]:
                self._mem_bytes -= self._mem.pop(key).nbytes
            stale = [k for k in self._disk if k[1] != keep]
            paths = []
            for key in stale:
                path, n = self._disk.pop(key)
                self._disk_used -= n
                paths.append(path)
        for path in paths:
            _unlink(path)

    def close(self) -> None:
        self.invalidate(None)
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    # ---- internals (lock held) -----------------------------------------------------------
    def _store(self, key, frame: np.ndarray) -> None:
        old = self._mem.pop(key, None)
        if old is not None:
            self._mem_bytes -= old.nbytes
        self._mem[key] = frame
        self._mem_bytes += frame.nbytes
        while self._mem_bytes > self.max_bytes and len(self._mem) > 1:
            k, f = self._mem.popitem(last=False)
            self._mem_bytes -= f.nbytes
            self._spill(k, f)

    def _spill(self, key, frame: np.ndarray) -> None:
        if self.disk_bytes <= 0 or frame.nbytes > self.disk_bytes:
            return
        if self._folder is None:
            self._folder = tempfile.mkdtemp(prefix="tssw-render-cache-")
        path = os.path.join(self._folder, f"{key[1]}-{key[0]}.npy")
        try:
            np.save(path, frame, allow_pickle=False)
        except OSError:
            return  # a full disk only costs a re-render
        self._disk[key] = (path, frame.nbytes)
        self._disk_used += frame.nbytes
        while self._disk_used > self.disk_bytes and self._disk:
            _, (p, n) = self._disk.popitem(last=False)
            self._disk_used -= n
            _unlink(p)


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def ahead_order(playhead: int, a: int, b: int, loop: bool) -> np.ndarray:
    """Frames in playback order from ``playhead``: to ``b - 1``, then from ``a`` when
    looping; ``a <= t < b``. A playhead outside ``[a, b)`` plays to the clip's end."""
    playhead = int(playhead)
    if not a <= playhead < b:
        return np.arange(max(playhead, 0), b) if playhead < a else np.zeros(0, int)
    order = np.arange(playhead, b)
    return np.concatenate([order, np.arange(a, playhead)]) if loop else order


class RenderAhead:
    """A thread rendering frames ahead of the playhead into a :class:`RenderCache`.

    ``set_job`` names what to render (fingerprint, a factory building the renderer on the
    thread, the range and loop); ``move`` follows the playhead. The thread renders the
    first frame in playback order the cache lacks, at most ``limit`` frames ahead (so it
    never evicts the frames about to be shown), then sleeps until the job or the playhead
    changes. ``on_rendered(t, fp)`` and ``on_error(text)`` are called on this thread.
    """

    def __init__(
        self,
        cache: RenderCache,
        on_rendered: Callable[[int, str], None] | None = None,
        on_error: Callable[[str], None] | None = None,
    ) -> None:
        self.cache = cache
        self.on_rendered, self.on_error = on_rendered, on_error
        self._cond = threading.Condition()
        self._job: tuple | None = None  # (fp, factory, a, b, loop, limit)
        self._playhead = 0
        self._serial = 0
        self._stop = False
        self._renderer = None
        self._renderer_fp: str | None = None
        self._thread = threading.Thread(target=self._run, name="tssw-render-ahead", daemon=True)
        self._thread.start()

    def set_job(self, fp: str, factory: Callable[[], object], a: int, b: int,
                loop: bool = True, limit: int = 10**9) -> None:  # fmt: skip
        """Render frames ``a <= t < b`` for fingerprint ``fp`` (``factory()`` builds the
        renderer when ``fp`` is new); ``limit`` caps how far ahead it renders."""
        with self._cond:
            self._job = (fp, factory, int(a), int(b), bool(loop), int(limit))
            self._serial += 1
            self._cond.notify_all()

    def clear(self) -> None:
        """Stop rendering (the current frame is finished and dropped)."""
        with self._cond:
            self._job = None
            self._serial += 1
            self._cond.notify_all()

    def move(self, playhead: int) -> None:
        with self._cond:
            if int(playhead) != self._playhead:
                self._playhead = int(playhead)
                self._cond.notify_all()

    @property
    def idle(self) -> bool:
        """True when nothing is left to render for the current job and playhead."""
        with self._cond:
            return self._next() is None

    def stop(self, timeout: float = 10.0) -> bool:
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        self._thread.join(timeout)
        return not self._thread.is_alive()

    # ---- thread --------------------------------------------------------------------------
    def _next(self):
        """(serial, fp, factory, t) of the next frame to render, or None (lock held)."""
        if self._job is None:
            return None
        fp, factory, a, b, loop, limit = self._job
        for t in ahead_order(self._playhead, a, b, loop)[:limit]:
            if not self.cache.has(int(t), fp):
                return self._serial, fp, factory, int(t)
        return None

    def _run(self) -> None:
        try:
            # Below the GUI and decoding threads: rendering ahead is background work.
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
        except (AttributeError, OSError):
            pass  # not Linux, or not allowed: run at normal priority
        try:
            while True:
                with self._cond:
                    while not self._stop and (task := self._next()) is None:
                        self._cond.wait()
                    if self._stop:
                        return
                _, fp, factory, t = task
                try:
                    if self._renderer_fp != fp:
                        self._close_renderer()
                        self._renderer, self._renderer_fp = factory(), fp
                    frame = self._renderer.render(t)
                except Exception as exc:  # the renderer's error ends this job, not the thread
                    with self._cond:
                        if self._job is not None and self._job[0] == fp:
                            self._job = None
                    self._close_renderer()
                    if self.on_error is not None:
                        self.on_error(f"{type(exc).__name__}: {exc}")
                    continue
                with self._cond:  # a new range or playhead keeps the frame, new parameters not
                    current = self._job is not None and self._job[0] == fp
                if current:
                    self.cache.put(t, fp, frame)
                    if self.on_rendered is not None:
                        self.on_rendered(t, fp)
        finally:
            self._close_renderer()

    def _close_renderer(self) -> None:
        renderer, self._renderer, self._renderer_fp = self._renderer, None, None
        close = getattr(renderer, "close", None)
        if close is not None:
            close()
