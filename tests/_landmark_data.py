"""Shared test inputs for the landmark tests: real frames of the bundled sample clip."""

from __future__ import annotations

import functools
import os

import av
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "resources", "sample", "grid_bbaf2n.mpg")
LFPW_IMAGE = os.path.join(ROOT, "resources", "landmarks", "image_0002.png")
LFPW_PTS = os.path.join(ROOT, "resources", "landmarks", "image_0002.pts")


@functools.cache
def sample_frames() -> tuple[np.ndarray, ...]:
    """All frames of the sample clip, decoded with PyAV: (288, 360, 3) uint8 BGR each."""
    with av.open(SAMPLE) as c:
        return tuple(f.to_ndarray(format="bgr24") for f in c.decode(video=0))


def two_faces(frame: np.ndarray) -> np.ndarray:
    """A 310x520 frame holding two faces: the sample's face crop enlarged 1.25x on the left
    (face box about 155 px) and a mirrored copy at 0.85x on the right (about 105 px)."""
    import cv2

    crop = frame[40:288, 50:270]  # 248 x 220 around the face
    big = cv2.resize(crop, None, fx=1.25, fy=1.25, interpolation=cv2.INTER_LINEAR)
    small = cv2.resize(crop[:, ::-1], None, fx=0.85, fy=0.85, interpolation=cv2.INTER_AREA)
    out = np.empty((310, 520, 3), np.uint8)
    out[:] = crop[5, 5]
    out[: big.shape[0], : big.shape[1]] = big
    y = (310 - small.shape[0]) // 2
    out[y : y + small.shape[0], 320 : 320 + small.shape[1]] = small
    return out
