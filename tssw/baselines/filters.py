"""Temporal filters on landmark tracks: the "smooth the landmarks, then warp" baselines."""

from __future__ import annotations

import numpy as np

# One implementation of the One Euro filter serves the tracker's optional smoothing and the
# "filter the landmarks, then warp per frame" baseline.
from tssw.landmarks.filters import OneEuroFilter

__all__ = ["OneEuroFilter", "moving_average"]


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
