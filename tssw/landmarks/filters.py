"""One Euro filter (Casiez, Roussel and Vogel, CHI 2012) for landmark arrays.

An adaptive low-pass: the cut-off frequency rises with the signal's speed, so a still face
is smoothed strongly (less jitter) while fast motion keeps little lag. Off by default in the
tracker: TSSW's own temporal smoothing is the point of the product, and the benchmark
compares both.
"""

from __future__ import annotations

import math

import numpy as np


def _alpha(cutoff: float, dt: float) -> float:
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / dt)


class OneEuroFilter:
    """Filter a stream of equally shaped float arrays, e.g. (68, 2) points.

    Parameters
    ----------
    fps : float
        Sample rate (frames per second); ``dt = 1 / fps`` unless ``__call__`` is given a time.
    min_cutoff : float
        Cut-off (Hz) at rest: lower means less jitter and more lag when starting to move.
    beta : float
        Speed coefficient (per pixel/s): higher means less lag in fast motion.
    d_cutoff : float
        Cut-off (Hz) of the derivative estimate.

    Notes
    -----
    Elements that are NaN pass through as NaN and restart their own filter state when they
    come back, so a point lost for a while does not drag its old position along.
    """

    def __init__(self, fps: float, min_cutoff: float = 1.0, beta: float = 0.05, d_cutoff=1.0):
        if fps <= 0 or min_cutoff <= 0 or d_cutoff <= 0 or beta < 0:
            raise ValueError("fps, min_cutoff and d_cutoff must be > 0 and beta >= 0")
        self.dt = 1.0 / float(fps)
        self.min_cutoff = float(min_cutoff)
        self.beta = float(beta)
        self.d_cutoff = float(d_cutoff)
        self.reset()

    def reset(self) -> None:
        """Forget the past (call at a shot cut or when the face is lost)."""
        self._x = None
        self._dx = None

    def __call__(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Filter one sample; returns a new array of the same shape."""
        x = np.asarray(x, dtype=np.float64)
        dt = self.dt if dt is None else float(dt)
        if self._x is None or self._x.shape != x.shape:
            self._x = x.copy()
            self._dx = np.zeros_like(x)
            return x.copy()
        prev = np.where(np.isfinite(self._x), self._x, x)  # restart points that came back
        dx = (x - prev) / dt
        a_d = _alpha(self.d_cutoff, dt)
        dx_hat = a_d * dx + (1 - a_d) * np.where(np.isfinite(self._dx), self._dx, 0.0)
        # One cut-off per point (x and y together) so a point is smoothed as a whole.
        speed = np.linalg.norm(dx_hat, axis=-1, keepdims=True) if x.ndim >= 2 else abs(dx_hat)
        cutoff = self.min_cutoff + self.beta * speed
        tau = 1.0 / (2.0 * np.pi * cutoff)
        a = 1.0 / (1.0 + tau / dt)
        out = a * x + (1 - a) * prev
        self._x = out
        self._dx = dx_hat
        return out.copy()
