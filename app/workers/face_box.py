"""The face-box fit on a worker: the user's box on one frame -> 68 landmarks
(:func:`tssw.landmarks.face_box.fit_in_box`, a local upsampled search), off the GUI thread
(the first call loads dlib's models, about a second)."""

from __future__ import annotations

import threading

_DETECTOR = None
_LOCK = threading.Lock()


def detector():
    """One shared :class:`tssw.landmarks.detector.DlibDetector` for box fits."""
    global _DETECTOR
    with _LOCK:
        if _DETECTOR is None:
            from tssw.landmarks.detector import DlibDetector

            _DETECTOR = DlibDetector()
        return _DETECTOR


def fit_box(frame, t: int, box):
    """Generator (a worker's body): yields ``(t, BoxFit)`` once."""
    from tssw.landmarks.face_box import fit_in_box

    yield t, fit_in_box(detector(), frame, box)
