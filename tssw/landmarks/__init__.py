"""Face landmarks: dlib detection, video tracking, forehead points, sequences on disk.

Points are ``(K, 2)`` float arrays of ``(x, y)`` pixels, 0-based, NaN for missing; the
layout is iBUG 68 (see :mod:`tssw.landmarks.layout` for the paper's 66 and the mapping).
"""

from tssw.landmarks.detector import DlibDetector, Face
from tssw.landmarks.filters import OneEuroFilter
from tssw.landmarks.forehead import auto_forehead, place_forehead, propagate_forehead
from tssw.landmarks.io import (
    load_csv,
    load_json,
    load_pts_folder,
    read_pts,
    save_csv,
    save_json,
    save_pts_folder,
    write_pts,
)
from tssw.landmarks.layout import STABLE, TO66, face_hull, interocular, to66, to68
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
from tssw.landmarks.tracker import FaceTracker, TrackResult

__all__ = [
    "STABLE",
    "TO66",
    "DlibDetector",
    "Face",
    "FaceTracker",
    "LandmarkSequence",
    "OneEuroFilter",
    "TrackResult",
    "VideoIdentity",
    "auto_forehead",
    "face_hull",
    "interocular",
    "load_csv",
    "load_json",
    "load_pts_folder",
    "place_forehead",
    "propagate_forehead",
    "read_pts",
    "save_csv",
    "save_json",
    "save_pts_folder",
    "to66",
    "to68",
    "write_pts",
]
