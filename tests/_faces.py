"""Helpers for the mode tests: real face shapes placed in pixel frames (no /work/shared)."""

from __future__ import annotations

import numpy as np

from tssw.modes import beauty_set, pose


def mean_face() -> np.ndarray:
    """The bundled training set's mean shape (68, 2), interocular distance 1, eyes at 0."""
    return beauty_set.load().shapes.mean(axis=0)


def place(shape: np.ndarray, scale=80.0, angle_deg=0.0, center=(180.0, 150.0)) -> np.ndarray:
    """A normalized shape moved into pixels by a similarity."""
    a = np.deg2rad(angle_deg)
    R = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return shape @ R.T + np.asarray(center)


def open_mouth(shape: np.ndarray, amount: float) -> np.ndarray:
    """Drop the lower lip, the inner lower lip and the chin by ``amount`` (normalized units)."""
    out = shape.copy()
    lower = [55, 56, 57, 58, 59, 65, 66, 67, 5, 6, 7, 8, 9, 10, 11]
    out[lower, 1] += amount
    return out


__all__ = ["mean_face", "open_mouth", "place", "pose"]
