"""The editor's render cache: edited frames rendered ahead of the playhead on a worker.

Playback shows an edited frame only if it was rendered before the playhead got there, so
the session hands every settled set of parameters to :class:`RenderService`, which keys
frames by a fingerprint of the preview spec (mode, its parameters, solver settings,
landmarks with edits) in a bounded memory + disk :class:`tssw.render_cache.RenderCache`
and renders the in/out range from the playhead onwards on a
:class:`tssw.render_cache.RenderAhead` thread. ``rendered(t)`` tells the timeline's cache
bar; ``frame(t)`` is a dictionary lookup the GUI thread may call for every shown frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from PySide6.QtCore import QObject, Signal

from app.workers.engine import FrameRequest, PreviewComputer, PreviewSpec, open_clip
from tssw.render_cache import MiB, RenderAhead, RenderCache, fingerprint

MEMORY_BYTES = 768 * MiB  # ~280 frames of 720p
DISK_BYTES = 3072 * MiB


def spec_fingerprint(spec: PreviewSpec) -> str:
    """What a rendered frame depends on (the MBA comparison and version do not count)."""
    return fingerprint(
        spec.mode, spec.mode_params, spec.alpha, spec.beta, spec.method, spec.warmup,
        spec.points, spec.forehead_anchors,
    )  # fmt: skip


class SpecRenderer:
    """``render(t) -> (H, W, 3) uint8 BGR``: the edited frame for one spec, on its own
    reader, through the preview's per-frame pipeline (consecutive frames continue the
    warper's state, as the export does)."""

    def __init__(self, spec: PreviewSpec, path: str) -> None:
        reader, info = open_clip(path)
        self.computer = PreviewComputer(reader, info)
        self.spec = dataclasses.replace(spec, compare_mba=False)

    def render(self, t: int) -> np.ndarray:
        return self.computer.preview(FrameRequest(t, self.spec), self.spec.warmup).edited

    def close(self) -> None:
        self.computer.close()


class RenderService(QObject):
    """Owns the cache and its render-ahead thread for the open clip.

    Signals
    -------
    rendered(int) : frame ``t`` of the current parameters is now cached.
    failed(str) : rendering stopped with this error (missing template, ...).
    """

    rendered = Signal(int)
    failed = Signal(str)

    def __init__(self, parent: QObject | None = None, memory_bytes: int = MEMORY_BYTES,
                 disk_bytes: int = DISK_BYTES) -> None:  # fmt: skip
        super().__init__(parent)
        self.cache = RenderCache(memory_bytes, disk_bytes)
        self.ahead = RenderAhead(self.cache, self._on_rendered, self.failed.emit)
        self.fp: str | None = None
        self._fp_of: tuple[int, str] | None = None  # (id(spec), fp): hash a spec once
        self._spec: PreviewSpec | None = None

    def fingerprint_of(self, spec: PreviewSpec | None) -> str | None:
        if spec is None:
            return None
        if self._fp_of is None or self._fp_of[0] != id(spec) or self._spec is not spec:
            self._fp_of, self._spec = (id(spec), spec_fingerprint(spec)), spec
        return self._fp_of[1]

    def retarget(self, spec: PreviewSpec | None) -> bool:
        """Make ``spec`` current: lookups miss at once if it changed, older frames are freed
        and rendering stops until :meth:`start`. Returns True when the spec changed."""
        fp = self.fingerprint_of(spec)
        if fp == self.fp:
            return False
        self.fp = fp
        self.ahead.clear()
        self.cache.invalidate(keep=fp)
        return True

    def start(self, spec: PreviewSpec, path: str, frame_bytes: int, a: int, b: int,
              playhead: int) -> None:  # fmt: skip
        """Render frames ``a <= t < b`` for ``spec`` from ``playhead`` on, looping; at most
        what the cache holds, so the frames about to be shown are never evicted."""
        self.retarget(spec)
        limit = max(1, int(0.9 * self.cache.capacity(frame_bytes)))
        self.ahead.move(playhead)
        self.ahead.set_job(self.fp, lambda: SpecRenderer(spec, path), a, b, True, limit)

    def stop_rendering(self) -> None:
        self.ahead.clear()

    def move(self, playhead: int) -> None:
        self.ahead.move(playhead)

    def frame(self, t: int) -> np.ndarray | None:
        """The cached edited frame ``t`` for the current parameters, or None."""
        return None if self.fp is None else self.cache.get(t, self.fp)

    def cached_mask(self, n: int) -> np.ndarray:
        """(n,) bool: frames cached for the current parameters."""
        mask = np.zeros(n, bool)
        if self.fp is not None:
            ts = self.cache.frames(self.fp)
            mask[ts[ts < n]] = True
        return mask

    def reset(self) -> None:
        """A new clip: forget every frame."""
        self.ahead.clear()
        self.fp, self._fp_of, self._spec = None, None, None
        self.cache.invalidate(None)

    def close(self) -> None:
        self.ahead.stop()
        self.cache.close()

    def _on_rendered(self, t: int, fp: str) -> None:  # on the render thread
        if fp == self.fp:
            self.rendered.emit(t)
