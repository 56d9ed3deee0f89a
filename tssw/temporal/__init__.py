"""Temporal coherence of a face track: shot cuts and face identity (more to come).

- :mod:`tssw.temporal.shots`: where a video cuts to a new shot (colour histograms).
- :mod:`tssw.temporal.identity`: who a face is (dlib's 128-D descriptor), so a track is
  kept on its person through losses and never taken over by another face.
"""

from tssw.temporal.identity import SAME_PERSON, Gallery, distance, face_descriptor
from tssw.temporal.shots import ShotDetector, detect_cuts

__all__ = ["SAME_PERSON", "Gallery", "ShotDetector", "detect_cuts", "distance", "face_descriptor"]
