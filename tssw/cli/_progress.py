"""A small text progress bar for long commands (stderr, so stdout stays parseable)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """Print ``label [#####.....] done/total  fps  ETA`` on one stderr line.

    Parameters
    ----------
    total : int or None
        Number of steps, or None when unknown (then only counts are shown).
    label : str
        Text before the bar.
    """

    def __init__(self, total: int | None, label: str = "", stream=None, min_interval=0.2):
        self.total = total
        self.label = label
        self.stream = stream or sys.stderr
        self.min_interval = min_interval
        self.start = time.perf_counter()
        self._last = 0.0
        self._first = None  # (time, done) of the first update: rates count from there
        self.done = 0

    def update(self, done: int, total: int | None = None) -> None:
        """Set the number of finished steps and redraw at most every ``min_interval`` s."""
        self.done = done
        if total is not None:
            self.total = total
        now = time.perf_counter()
        if now - self._last < self.min_interval and done != self.total:
            return
        self._last = now
        if self._first is None:
            self._first = (now, done)
        # The rate over the steps since the first update, once half a second has passed: a
        # first step that came at once (a cached frame) no longer shows "231588.7/s".
        span = now - self._first[0]
        rate = (done - self._first[1]) / span if span >= 0.5 else None
        shown = "   --.-/s" if rate is None else f"{rate:6.1f}/s"
        if self.total:
            frac = min(done / self.total, 1.0)
            bar = "#" * int(frac * 30) + "." * (30 - int(frac * 30))
            eta = (self.total - done) / rate if rate else None
            left = "  --.-s" if eta is None else f"{eta:5.1f}s"
            text = f"\r{self.label} [{bar}] {done}/{self.total} {shown} ETA {left}"
        else:
            text = f"\r{self.label} {done} {shown}"
        if self.stream.isatty() or done == self.total:
            self.stream.write(text)
            self.stream.flush()

    def close(self) -> None:
        """End the line."""
        elapsed = time.perf_counter() - self.start
        self.stream.write(f"\r{self.label} {self.done} done in {elapsed:.1f}s\n")
        self.stream.flush()
