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

import numpy as np
from PySide6.QtCore import QObject, Signal

from app.workers.engine import PreviewSpec, make_mode, open_clip
from tssw.render_cache import MiB, RenderAhead, RenderCache, fingerprint

MEMORY_BYTES = 768 * MiB  # ~280 frames of 720p
DISK_BYTES = 3072 * MiB


def spec_fingerprint(spec: PreviewSpec) -> str:
    """What a rendered frame depends on (the MBA comparison, the preview's warm-up and
    the version do not count: an undo back to cached parameters hits)."""
    from tssw.pipeline import method_spec

    # alpha and beta only where the method's warper uses them (see PreviewSpec.output_key)
    solver = (spec.alpha, spec.beta) if method_spec(spec.method)[1] != "mba" else ()
    from app.workers.track import spec_track

    tr = spec_track(spec)  # confidences and cuts change the smoothed track
    return fingerprint(
        spec.mode, spec.mode_params, solver, spec.method, spec.points,
        spec.forehead_anchors, spec.keyframes, tr.confidence, tr.point_confidence,
        tr.corrected, tr.cuts,
    )  # fmt: skip


class ExportRenderer:
    """``render(t) -> (H, W, 3) uint8 BGR``: frame ``t`` exactly as the export renders it
    (``tssw.pipeline.FrameRenderer`` on the same landmark sequence, mode and method), on
    its own reader. Built on the render thread: preparing the mode and the track costs a
    pass over the clip's landmarks.

    A stateful (TSSW) method is warmed up from where the export's state would start (the
    clip's start or the last faceless frame before ``t``), once: consecutive frames
    continue it, as the export does.
    """

    def __init__(self, spec: PreviewSpec, info) -> None:
        from app.workers.track import track_clip
        from tssw.pipeline import FrameRenderer

        self.mode = make_mode(spec.mode, dict(spec.mode_params))
        clip, _ = track_clip(spec, info)  # the export's clip, keyframes included
        self.mode.prepare(clip)
        self.renderer = FrameRenderer(clip, self.mode, spec.method, spec.alpha, spec.beta)
        self.reader, _ = open_clip(info.path)
        self._last = -2

    def render(self, t: int) -> np.ndarray:
        r = self.renderer
        if r.stateful and t != self._last + 1:
            start = t
            while start > 0 and r.weight(start - 1) > 0:
                start -= 1
            for s in range(start, t):
                r.advance(s)
        self._last = t
        out, _ = r.render(t, self.reader.frame(t))
        return out

    def close(self) -> None:
        self.reader.close()
        getattr(self.mode, "close", lambda: None)()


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

    def start(self, spec: PreviewSpec, info, a: int, b: int, playhead: int) -> None:
        """Render frames ``a <= t < b`` for ``spec`` from ``playhead`` on, looping; at most
        what the cache holds, so the frames about to be shown are never evicted."""
        self.retarget(spec)
        limit = max(1, int(0.9 * self.cache.capacity(info.width * info.height * 3)))
        self.ahead.move(playhead)
        self.ahead.set_job(self.fp, lambda: ExportRenderer(spec, info), a, b, True, limit)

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
