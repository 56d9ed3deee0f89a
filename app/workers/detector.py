"""One dlib face detector per process, shared by every analysis of the editor.

Loading dlib's 68-point shape predictor (``DlibDetector()``) takes about half a second and
holds the GIL the whole time, whatever thread does it: done on a worker it still froze the
GUI thread for ~440 ms at the start of every landmark analysis. The editor therefore loads
it once, before the main window is shown (:func:`preload`), and every analysis reuses it.
"""

from __future__ import annotations

import threading

from tssw.landmarks import DlibDetector

_lock = threading.Lock()
_shared: SharedDetector | None = None


class SharedDetector(DlibDetector):
    """A DlibDetector whose HOG scan is serialised: dlib's object detector keeps its image
    pyramid in the object, so two threads scanning at once would corrupt each other (the
    shape predictor is stateless and needs no lock)."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self._scan_lock = threading.Lock()

    def _scan(self, gray, upsample: int, threshold: float):
        with self._scan_lock:
            return super()._scan(gray, upsample, threshold)


def shared_detector() -> SharedDetector:
    """The process's detector with the tracker's default settings (loaded on first use)."""
    global _shared
    with _lock:
        if _shared is None:
            _shared = SharedDetector()
        return _shared


def preload() -> None:
    """Load the detector now (call before the main window is shown)."""
    shared_detector()


_still: SharedDetector | None = None


def still_detector() -> SharedDetector:
    """The detector for a still photo (a one-frame clip): upsampled once, as the makeup
    template's, so the smaller faces of a photo are found (loaded on first use)."""
    global _still
    with _lock:
        if _still is None:
            _still = SharedDetector(upsample=1)
        return _still
