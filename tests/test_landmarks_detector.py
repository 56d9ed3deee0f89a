"""The real dlib detector on real faces: the sample clip and one annotated LFPW image."""

import cv2
import numpy as np
import pytest

from tests._landmark_data import LFPW_IMAGE, LFPW_PTS, sample_frames, two_faces
from tssw.landmarks import DlibDetector, interocular
from tssw.landmarks.confidence import shape_plausibility
from tssw.landmarks.io import read_pts
from tssw.landmarks.layout import face_hull


@pytest.fixture(scope="module")
def detector():
    return DlibDetector()


def test_detects_the_sample_face_with_points_inside_it(detector):
    frame = sample_frames()[0]
    faces = detector.detect(frame)
    assert len(faces) == 1
    f = faces[0]
    x0, y0, x1, y1 = f.bbox
    # The GRID speaker sits in the middle of the 360x288 frame, face about 120 px wide.
    assert 80 < x1 - x0 < 180 and 60 < x0 and x1 < 300 and 60 < y0 and y1 < 288
    assert f.points.shape == (68, 2) and np.isfinite(f.points).all()
    hull = face_hull(f.points)
    # Eyes, nose and mouth lie inside the jaw/brow outline, and the eyes above the mouth.
    for i in (36, 39, 42, 45, 30, 33, 48, 54, 62):
        assert cv2.pointPolygonTest(hull.astype(np.float32), tuple(f.points[i]), True) > 2
    assert f.points[36:48, 1].mean() < f.points[48:68, 1].mean() - 20
    assert 40 < interocular(f.points) < 100
    assert shape_plausibility(f.points) == 1.0


def test_nme_on_the_shipped_annotated_image(detector):
    image = cv2.imread(LFPW_IMAGE)
    truth = read_pts(LFPW_PTS)
    faces = detector.detect(image)
    assert len(faces) >= 1
    nme = np.linalg.norm(faces[0].points - truth, axis=1).mean() / interocular(truth)
    # dlib measured 0.019 here; 300-W results for this model are about 0.02-0.06.
    assert nme < 0.05


def test_fit_in_a_given_box_matches_detection(detector):
    frame = sample_frames()[10]
    face = detector.detect(frame)[0]
    pts, plaus = detector.fit(frame, face.bbox)
    np.testing.assert_allclose(pts, face.points, atol=1.0)
    assert plaus == 1.0
    with pytest.raises(ValueError):
        detector.fit(frame, (10, 10, 5, 20))


def test_two_faces_sorted_largest_first(detector):
    faces = detector.detect(two_faces(sample_frames()[0]))
    assert len(faces) == 2
    assert faces[0].area > faces[1].area
    assert faces[0].points[:, 0].max() < 300 < faces[1].points[:, 0].min()


def test_no_face_gives_an_empty_list(detector):
    assert detector.detect(np.full((240, 320, 3), 128, np.uint8)) == []
    frame = sample_frames()[0].copy()
    frame[:, 60:300] = frame[5, 5]  # the face painted over with background
    assert detector.detect(frame) == []
    assert detector.face_score(frame, (93, 120, 217, 245)) < -0.5


def test_bad_images_are_value_errors(detector):
    with pytest.raises(ValueError):
        detector.detect(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(ValueError):
        detector.detect(np.zeros((10, 10, 5), np.uint8))
