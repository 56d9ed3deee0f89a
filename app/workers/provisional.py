"""The preview's track while the landmark analysis is still running: causal smoothing.

The export's zero-lag smoother (:func:`tssw.temporal.prepare_track`) looks at the frames
after each one, which do not exist yet while the analysis streams in; recomputing it for
the whole clip at every new chunk also cost the preview 100-400 ms. Until the analysis
ends the preview instead smooths the frames analysed so far with
:class:`tssw.temporal.CausalSmoother` (One Euro filters on the head's similarity and on
the shape in face coordinates), which only ever looks back: each new chunk continues the
filter from where it stopped. The window says the preview is provisional; once the clip
is analysed the preview is the export's frame again.
"""

from __future__ import annotations

import numpy as np

from tssw.modes.base import Clip

#: What the window says of a preview made on the causal track.
PROVISIONAL = ("provisional until the landmark analysis ends (causal smoothing of the "
               "frames analysed so far; then the export's zero-lag track)")  # fmt: skip


class CausalTrack:
    """Streaming causal smoothing of a clip's track for the preview.

    :meth:`clip` returns the clip of frames ``0 .. analysed-1`` smoothed causally (the
    later frames have no face yet). Frames already smoothed are kept when the next call
    only adds frames; a change to an earlier frame (a hand edit) starts over.
    """

    def __init__(self, fps: float) -> None:
        self.fps = float(fps)
        self._key = None
        self._points = None  # (done, 68, 2) the input smoothed so far
        self._out = None  # (T, 68, 2) smoothed points, NaN past ``done``
        self._done = 0
        self._smoother = None

    def points(self, points: np.ndarray, analysed: int, key=None) -> np.ndarray:
        """(T, 68, 2) causally smoothed ``points`` ((T, 68, 2), NaN: no face) of frames
        ``< analysed``; NaN after. ``key`` names anything else the track depends on."""
        from tssw.temporal import CausalSmoother

        n = len(points)
        analysed = int(min(max(analysed, 0), n))
        d = self._done
        fresh = (
            self._out is None
            or key != self._key
            or len(self._out) != n
            or analysed < d
            or not np.array_equal(self._points[:d], points[:d], equal_nan=True)
        )
        if fresh:
            self._key, self._done, d = key, 0, 0
            self._out = np.full((n, 68, 2), np.nan)
            self._points = np.full((n, 68, 2), np.nan)
            self._smoother = CausalSmoother(self.fps)
        for t in range(d, analysed):
            self._out[t] = self._smoother(points[t])
        self._points[d:analysed] = points[d:analysed]
        self._done = analysed
        return self._out.copy()

    def unchanged(self, points: np.ndarray, upto: int) -> bool:
        """True when frames ``< upto`` of ``points`` are those smoothed already."""
        if self._points is None or upto > self._done or len(points) != len(self._points):
            return False
        return np.array_equal(self._points[:upto], points[:upto], equal_nan=True)

    def clip(self, spec, size: tuple[int, int]) -> Clip:
        """The provisional :class:`~tssw.modes.Clip` of ``spec`` (``spec.analysed`` frames
        analysed): causal points, forehead points placed on them, keyframe weights."""
        from app.workers.engine import clip_forehead

        n = len(spec.points)
        pts = self.points(spec.points, spec.analysed if spec.analysed >= 0 else n)
        return Clip(
            points=pts,
            forehead=clip_forehead(pts, spec.forehead_anchors),
            size=tuple(size),
            fps=self.fps,
            weight=spec.edit_weight(n),
        )
