"""Landmarks of a face the user boxed by hand (a frame where detection found none).

The box says where the face is, so the search is local and more sensitive than a whole-frame
scan: the region around the box is rescaled so the box is about :data:`BOX_WINDOWS` HOG
windows wide, scanned with one upsampling and a lowered threshold, and the detection
overlapping the box best is fitted at full resolution. When nothing there scores as a face
(a profile, a dark or blurred face), the shape predictor is run in the user's box itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from tssw.landmarks.detector import HOG_WINDOW, DlibDetector, box_iou, to_gray

BOX_WINDOWS = 1.6  # the boxed face is scanned about this many HOG windows wide
MIN_BOX = 12  # px: a smaller box is refused
SCAN_THRESHOLD = -0.5  # the user vouches for a face: accept weaker HOG windows
MIN_IOU = 0.25  # a detection must overlap the user's box this much to count


@dataclass
class BoxFit:
    """The face found in a user's box.

    Attributes
    ----------
    points : (68, 2) float array, ``(x, y)`` pixels of the frame.
    confidence : float in [0, 1], the shape's plausibility.
    bbox : ``(x0, y0, x1, y1)`` the box the points were fitted in (the detection's, or the
        user's box when ``detected`` is False).
    detected : a HOG detection inside the box was found and used.
    """

    points: np.ndarray
    confidence: float
    bbox: tuple[float, float, float, float]
    detected: bool


def clean_box(box, shape) -> tuple[float, float, float, float]:
    """``box`` (any two corners) ordered and clipped to a frame of ``shape`` (H, W, ...);
    ValueError if it is not finite or smaller than :data:`MIN_BOX` px after clipping."""
    b = np.asarray(box, float).reshape(-1)
    if b.shape != (4,) or not np.isfinite(b).all():
        raise ValueError(f"a face box is 4 finite numbers (x0, y0, x1, y1), got {box!r}")
    h, w = shape[:2]
    x0, x1 = sorted((float(np.clip(b[0], 0, w)), float(np.clip(b[2], 0, w))))
    y0, y1 = sorted((float(np.clip(b[1], 0, h)), float(np.clip(b[3], 0, h))))
    if x1 - x0 < MIN_BOX or y1 - y0 < MIN_BOX:
        raise ValueError(
            f"the face box is too small ({x1 - x0:.0f}x{y1 - y0:.0f} px inside the frame; "
            f"at least {MIN_BOX}x{MIN_BOX})"
        )
    return x0, y0, x1, y1


def fit_in_box(detector: DlibDetector, image: np.ndarray, box) -> BoxFit:
    """Find and fit the face in ``box`` (x0, y0, x1, y1 px) of ``image`` ((H, W, 3) uint8
    BGR or (H, W) gray); see the module's docstring."""
    gray = to_gray(image)
    x0, y0, x1, y1 = clean_box(box, gray.shape)
    size = max(x1 - x0, y1 - y0)
    # The region around the box (half a box on each side), scaled so the box spans
    # BOX_WINDOWS HOG windows; one upsampling doubles that again for the scan.
    m = 0.5 * size
    h, w = gray.shape
    ax0, ay0 = int(max(x0 - m, 0)), int(max(y0 - m, 0))
    ax1, ay1 = int(min(x1 + m, w)), int(min(y1 + m, h))
    scale = BOX_WINDOWS * HOG_WINDOW / 2 / size
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    crop = cv2.resize(gray[ay0:ay1, ax0:ax1], None, fx=scale, fy=scale, interpolation=interp)
    best, best_iou = None, MIN_IOU
    for cx0, cy0, cx1, cy1, _score in detector._scan(crop, 1, SCAN_THRESHOLD):
        found = (cx0 / scale + ax0, cy0 / scale + ay0, cx1 / scale + ax0, cy1 / scale + ay0)
        iou = box_iou(found, (x0, y0, x1, y1))
        if iou >= best_iou:
            best, best_iou = found, iou
    bbox = best if best is not None else (x0, y0, x1, y1)
    points, confidence = detector.fit(gray, bbox)
    return BoxFit(points, float(confidence), tuple(float(v) for v in bbox), best is not None)
