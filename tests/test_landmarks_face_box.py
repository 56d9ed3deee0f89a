"""A face boxed by hand is found where the whole-frame detector misses it: the real dlib
detector, scanning upsampled inside the box only, on the bundled sample's face shrunk to
about 40 px (below the analysis' smallest face)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests.video_clips import SAMPLE

SCALE, AT = 0.3, (200, 100)  # the small face: the sample frame shrunk, placed at (x, y)


@pytest.fixture(scope="module")
def detector():
    from tssw.landmarks.detector import DlibDetector

    return DlibDetector()


def small_face_frame(frame: np.ndarray) -> np.ndarray:
    """(480, 640, 3) grey canvas with ``frame`` shrunk by SCALE at AT."""
    small = cv2.resize(frame, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_AREA)
    canvas = np.full((480, 640, 3), 90, np.uint8)
    x, y = AT
    canvas[y : y + small.shape[0], x : x + small.shape[1]] = small
    return canvas


def test_box_finds_a_face_the_frame_scan_misses(detector):
    from tssw.landmarks.face_box import fit_in_box
    from tssw.video import open_video

    with open_video(SAMPLE) as video:
        frame = video.frame(10)
    (ref,) = detector.detect(frame)
    canvas = small_face_frame(frame)
    assert detector.detect(canvas) == []  # the analysis would see no face here
    expected = ref.points * SCALE + np.array(AT)
    b = np.array(ref.bbox) * SCALE + np.array(AT * 2)
    fit = fit_in_box(detector, canvas, (b[2] + 5, b[3] + 3, b[0] - 4, b[1] - 6))  # any corners
    assert fit.detected and fit.confidence > 0.5
    err = np.linalg.norm(fit.points - expected, axis=1)
    assert np.median(err) < 1.5, np.median(err)  # px, on a face 37 px wide


def test_box_without_a_face_and_bad_boxes(detector):
    from tssw.landmarks.face_box import fit_in_box

    grey = np.full((200, 300, 3), 120, np.uint8)
    fit = fit_in_box(detector, grey, (50, 40, 150, 140))
    assert not fit.detected and fit.bbox == (50, 40, 150, 140)
    assert fit.points.shape == (68, 2) and np.isfinite(fit.points).all()
    with pytest.raises(ValueError, match="too small"):
        fit_in_box(detector, grey, (10, 10, 15, 90))
    with pytest.raises(ValueError, match="too small"):
        fit_in_box(detector, grey, (290, 190, 400, 300))  # mostly outside the frame
    with pytest.raises(ValueError, match="4 finite numbers"):
        fit_in_box(detector, grey, (0, 0, np.nan, 10))
