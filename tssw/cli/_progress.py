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
        elapsed = max(now - self.start, 1e-9)
        rate = done / elapsed
        if self.total:
            frac = min(done / self.total, 1.0)
            bar = "#" * int(frac * 30) + "." * (30 - int(frac * 30))
            eta = (self.total - done) / rate if rate > 0 else float("inf")
            text = f"\r{self.label} [{bar}] {done}/{self.total} {rate:6.1f}/s ETA {eta:5.1f}s"
        else:
            text = f"\r{self.label} {done} {rate:6.1f}/s"
        if self.stream.isatty() or done == self.total:
            self.stream.write(text)
            self.stream.flush()

    def close(self) -> None:
        """End the line."""
        elapsed = time.perf_counter() - self.start
        self.stream.write(f"\r{self.label} {self.done} done in {elapsed:.1f}s\n")
        self.stream.flush()
