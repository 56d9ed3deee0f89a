"""Face landmarks: dlib detection, video tracking, forehead points, sequences on disk.

Points are ``(K, 2)`` float arrays of ``(x, y)`` pixels, 0-based, NaN for missing; the
layout is iBUG 68 (see :mod:`tssw.landmarks.layout` for the paper's 66 and the mapping).
"""

from tssw.landmarks.detector import DlibDetector, Face
from tssw.landmarks.filters import OneEuroFilter
from tssw.landmarks.layout import STABLE, TO66, interocular, to66, to68
from tssw.landmarks.tracker import FaceTracker, TrackResult

__all__ = [
    "STABLE",
    "TO66",
    "DlibDetector",
    "Face",
    "FaceTracker",
    "OneEuroFilter",
    "TrackResult",
    "interocular",
    "to66",
    "to68",
]
