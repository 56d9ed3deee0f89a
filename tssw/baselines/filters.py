"""Temporal filters on landmark tracks: the "smooth the landmarks, then warp" baselines."""

from __future__ import annotations

import numpy as np


def moving_average(tracks: np.ndarray, window: int = 5) -> np.ndarray:
    """Causal moving average over the last ``window`` frames (what a live tool can do).

    Parameters
    ----------
    tracks : ndarray, shape (T, K, 2)

    Returns
    -------
    ndarray, shape (T, K, 2)
    """
    x = np.asarray(tracks, float)
    c = np.cumsum(np.concatenate([np.zeros_like(x[:1]), x]), axis=0)
    t = np.arange(1, len(x) + 1)
    lo = np.maximum(t - window, 0)
    return (c[t] - c[lo]) / (t - lo)[:, None, None]


class OneEuroFilter:
    """One Euro filter (Casiez, Roussel and Vogel 2012) for point arrays.

    Parameters
    ----------
    freq : float
        Sampling rate in Hz (the frame rate).
    min_cutoff : float
        Cutoff in Hz at zero speed (lower = smoother when still).
    beta : float
        Speed coefficient (higher = less lag when moving).
    d_cutoff : float
        Cutoff for the derivative.
    """

    def __init__(self, freq=25.0, min_cutoff=1.0, beta=0.05, d_cutoff=1.0):
        self.freq, self.min_cutoff, self.beta, self.d_cutoff = freq, min_cutoff, beta, d_cutoff
        self.x = None
        self.dx = None

    def _alpha(self, cutoff):
        tau = 1.0 / (2 * np.pi * cutoff)
        return 1.0 / (1.0 + tau * self.freq)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Filter one frame's points (any shape); NaN inputs restart the filter."""
        x = np.asarray(x, float)
        if self.x is None or not np.isfinite(x).all() or not np.isfinite(self.x).all():
            self.x, self.dx = x.copy(), np.zeros_like(x)
            return x.copy()
        dx = (x - self.x) * self.freq
        a_d = self._alpha(self.d_cutoff)
        self.dx = a_d * dx + (1 - a_d) * self.dx
        cutoff = self.min_cutoff + self.beta * np.abs(self.dx)
        a = self._alpha(cutoff)
        self.x = a * x + (1 - a) * self.x
        return self.x.copy()

    def run(self, tracks: np.ndarray) -> np.ndarray:
        """Filter a whole (T, ...) sequence."""
        return np.stack([self(x) for x in tracks])
