"""The tracker's answer for one frame (:class:`TrackResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackResult:
    """The tracker's answer for one frame.

    Attributes
    ----------
    index : int
        Frame index (0-based, in the order frames were given).
    points : (68, 2) float array
        The chosen track's landmarks, ``(x, y)`` pixels; all NaN when it is not in the frame.
    confidence : float
        In [0, 1], 0 when there is no face (see :mod:`tssw.landmarks.confidence`).
    track_id : int
        The chosen track's id, -1 when no face was found for it in this frame.
    detected : bool
        True when the full detector ran on this frame and confirmed or (re)started the track.
    faces : dict
        Every track present in this frame: ``{track_id: (68, 2) points}`` (unfiltered).
    point_confidence : (68,) float array or None
        Per-point confidence in [0, 1]: at most ``confidence``, lower on a covered region
        (:mod:`tssw.landmarks.occlusion`); zeros when there is no face. None: not computed.
    cut : bool
        True when this frame starts a new shot (:mod:`tssw.temporal.shots`).
    """

    index: int
    points: np.ndarray
    confidence: float
    track_id: int
    detected: bool
    faces: dict = field(default_factory=dict)
    point_confidence: np.ndarray | None = None
    cut: bool = False
