"""Shot cuts: where a video jumps to a new shot, from colour histograms of consecutive frames.

Each frame is reduced to a small HSV histogram (a thumbnail about 160 px wide, 16 hue x 4
saturation x 4 value bins, normalized). The distance between consecutive frames is the
Bhattacharyya distance of their histograms, in [0, 1]: about 0.02-0.1 within a shot (motion,
lighting flicker, compression), 0.4-0.9 at a cut to a different scene. A frame starts a new
shot when its distance exceeds both an absolute floor and ``ratio`` times the median of the
recent within-shot distances, so a busy shot (camera motion, flashing light) needs a larger
jump than a static one. A camera's exposure step changes the histogram as much as a cut
between two similar shots (0.21-0.29 on the webcam clips, against 0.19 between two GRID
speakers on the same blue background), but not the picture's layout: a jump whose 32x24
gray thumbnails still correlate above ``same_layout`` (0.995 at those exposure steps, at
most 0.97 across the shared clips' cuts) is not a cut. Nor is a change confined to a small
part of the picture, such as a hand or an object entering in front of the face: a cut
changes (by more than 25 Lab units) at least 9% of a 40x30 colour thumbnail's pixels on
every pair of the shared clips, an occluder popping over a GRID speaker's mouth 1.4-4.2%,
so ``min_changed`` is 6%. Frame 0 is never a cut.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

import cv2
import numpy as np

THUMB_WIDTH = 160
BINS = (16, 4, 4)


def thumbnail(frame: np.ndarray) -> np.ndarray:
    """The frame subsampled to about ``THUMB_WIDTH`` pixels wide (both cues read this): every
    k-th pixel of every k-th row, which costs nothing next to an area resize of a large
    frame and changes a histogram of the whole picture very little."""
    frame = np.asarray(frame)
    k = frame.shape[1] // THUMB_WIDTH
    return np.ascontiguousarray(frame[::k, ::k]) if k > 1 else frame


def frame_histogram(frame: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR (or (H, W) gray) frame -> (16 * 4 * 4,) float32 HSV histogram,
    summing to 1 (gray frames use the value channel only)."""
    small = thumbnail(frame)
    if small.ndim == 2:
        small = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
    hsv = cv2.cvtColor(np.ascontiguousarray(small[..., :3]), cv2.COLOR_BGR2HSV)
    hist = cv2.calcHist([hsv], [0, 1, 2], None, list(BINS), [0, 180, 0, 256, 0, 256])
    hist = hist.ravel()
    return hist / max(float(hist.sum()), 1.0)


def layout(frame: np.ndarray) -> np.ndarray:
    """(24, 32) float zero-mean, unit-norm gray thumbnail: the picture's layout."""
    frame = np.asarray(frame)
    if frame.ndim == 2:
        g = frame
    else:
        g = cv2.cvtColor(np.ascontiguousarray(frame[..., :3]), cv2.COLOR_BGR2GRAY)
    t = cv2.resize(g, (32, 24), interpolation=cv2.INTER_AREA).astype(np.float64)
    t -= t.mean()
    return t / (np.linalg.norm(t) + 1e-9)


def colour_thumb(frame: np.ndarray) -> np.ndarray:
    """(30, 40, 3) float32 Lab thumbnail (gray frames as gray)."""
    frame = np.asarray(frame)
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    t = cv2.resize(np.ascontiguousarray(frame[..., :3]), (40, 30), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(t, cv2.COLOR_BGR2LAB).astype(np.float32)


def changed_fraction(a: np.ndarray, b: np.ndarray, step: float = 25.0) -> float:
    """Fraction of two :func:`colour_thumb` pixels that differ by more than ``step``."""
    return float((np.linalg.norm(a - b, axis=2) > step).mean())


def histogram_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Bhattacharyya distance of two normalized histograms, in [0, 1]."""
    return float(cv2.compareHist(a, b, cv2.HISTCMP_BHATTACHARYYA))


class ShotDetector:
    """Online cut detection, one frame at a time (the tracker feeds it the decoded frames).

    Parameters
    ----------
    floor : float
        A cut needs a histogram distance of at least this much.
    ratio : float
        ... and at least this many times the median distance of the last ``window`` frames.
    window : int
        How many recent within-shot distances the median is taken over.

    same_layout : float
        A jump whose layouts (:func:`layout`) correlate above this is a change of exposure
        or white balance, not a cut.
    min_changed : float
        A cut changes at least this fraction of the picture (:func:`changed_fraction`).
    """

    def __init__(
        self,
        floor: float = 0.15,
        ratio: float = 4.0,
        window: int = 25,
        same_layout: float = 0.98,
        min_changed: float = 0.06,
    ):
        self.floor = float(floor)
        self.same_layout = float(same_layout)
        self.min_changed = float(min_changed)
        self.ratio = float(ratio)
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        self._prev = None
        self._recent: deque[float] = deque(maxlen=self.window)
        self.index = -1
        self.cuts: list[int] = []
        self.last_distance = 0.0

    def threshold(self) -> float:
        """The distance the next frame must exceed to count as a cut."""
        med = float(np.median(self._recent)) if self._recent else 0.0
        return max(self.floor, self.ratio * med)

    def update(self, frame: np.ndarray) -> bool:
        """Feed the next frame; True when it starts a new shot (never for the first frame)."""
        self.index += 1
        small = thumbnail(frame)
        cur = frame_histogram(small), layout(small), colour_thumb(small)
        prev, self._prev = self._prev, cur
        if prev is None:
            return False
        d = histogram_distance(prev[0], cur[0])
        self.last_distance = d
        if (
            d > self.threshold()
            and float((prev[1] * cur[1]).sum()) < self.same_layout
            and changed_fraction(prev[2], cur[2]) > self.min_changed
        ):
            self.cuts.append(self.index)
            self._recent.clear()  # the new shot's own statistics start now
            return True
        self._recent.append(d)
        return False


def detect_cuts(frames: Iterable[np.ndarray], **kw) -> list[int]:
    """Frame indices where a new shot starts (0 not included); ``kw`` as :class:`ShotDetector`."""
    det = ShotDetector(**kw)
    for frame in frames:
        det.update(frame)
    return det.cuts
