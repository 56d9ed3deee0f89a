"""The tracker on real frames: one result per frame, lost and found faces, two faces."""

import threading

import numpy as np
import pytest

from tests._landmark_data import sample_frames, two_faces
from tssw.errors import Cancelled
from tssw.landmarks import DlibDetector, FaceTracker, OneEuroFilter


@pytest.fixture(scope="module")
def detector():
    return DlibDetector()


def test_one_result_per_frame_without_detecting_every_frame(detector):
    frames = sample_frames()
    tracker = FaceTracker(detector, every=30)
    done = []
    results = list(tracker.track(frames, progress=lambda d, t: done.append(d), total=len(frames)))
    assert [r.index for r in results] == list(range(len(frames)))
    assert done[-1] == len(frames)
    assert all(r.track_id == 0 and np.isfinite(r.points).all() for r in results)
    assert all(0.5 < r.confidence <= 1.0 for r in results)
    assert tracker.stats["detections"] <= len(frames) // 30 + 2
    # Tracked points agree with a fresh detection on the same frame (no drift).
    for i in (37, 74):
        fresh = detector.detect(frames[i])[0].points
        assert np.linalg.norm(results[i].points - fresh, axis=1).mean() < 2.0


def test_face_that_leaves_and_comes_back(detector):
    frames = list(sample_frames()[:40])
    gone = range(12, 20)
    for i in gone:
        frames[i] = np.zeros_like(frames[i])
    results = list(FaceTracker(detector, every=50).track(frames))
    assert len(results) == 40
    for r in results:
        if r.index in gone:
            assert np.isnan(r.points).all() and r.confidence == 0.0 and r.track_id == -1
        else:
            assert np.isfinite(r.points).all() and r.track_id == 0, r.index
    assert results[20].detected  # found again by the detector, under its old id


def test_single_face_returning_elsewhere_keeps_its_id(detector):
    frames = list(sample_frames()[:30])
    for i in range(10, 16):
        frames[i] = np.zeros_like(frames[i])
    for i in range(16, 30):
        frames[i] = np.roll(frames[i], -90, axis=1)  # comes back 90 px to the left
    results = list(FaceTracker(detector).track(frames))
    assert [r.track_id for r in results[16:]] == [0] * 14
    assert results[20].points[:, 0].mean() < results[5].points[:, 0].mean() - 60


def test_sudden_jump_is_redetected_under_the_same_id(detector):
    frames = list(sample_frames()[:24])
    for i in range(12, 24):
        frames[i] = np.roll(frames[i], -100, axis=1)  # a cut: the face jumps 100 px
    tracker = FaceTracker(detector, every=100)
    results = list(tracker.track(frames))
    assert all(r.track_id == 0 and np.isfinite(r.points).all() for r in results)
    assert results[12].detected and tracker.stats["detections"] == 2
    assert abs(results[12].points[:, 0].mean() - results[11].points[:, 0].mean() + 100) < 5


def test_two_faces_are_separate_tracks_and_selectable(detector):
    frames = [two_faces(f) for f in sample_frames()[:8]]
    big = list(FaceTracker(detector).track(frames))
    small = list(FaceTracker(detector, track=1).track(frames))
    assert all(sorted(r.faces) == [0, 1] for r in big)
    assert all(r.track_id == 0 and r.points[:, 0].max() < 300 for r in big)
    assert all(r.track_id == 1 and r.points[:, 0].min() > 300 for r in small)
    missing = list(FaceTracker(detector, track=5).track(frames[:2]))
    assert all(np.isnan(r.points).all() and r.track_id == -1 for r in missing)


def test_still_image_and_empty_input(detector):
    frame = sample_frames()[0]
    (r,) = FaceTracker(detector).track([frame])
    assert r.detected and np.isfinite(r.points).all()
    assert list(FaceTracker(detector).track([])) == []


def test_cancel_stops_with_cancelled(detector):
    ev = threading.Event()
    gen = FaceTracker(detector).track(sample_frames(), cancel=ev)
    next(gen)
    ev.set()
    with pytest.raises(Cancelled):
        next(gen)


def test_bad_arguments():
    with pytest.raises(ValueError):
        FaceTracker(DlibDetector(), every=0)
    with pytest.raises(ValueError):
        FaceTracker(DlibDetector(), track=-1)


def test_one_euro_reduces_jitter_of_a_still_noisy_point_set():
    rng = np.random.default_rng(0)
    truth = rng.uniform(0, 100, size=(68, 2))
    f = OneEuroFilter(fps=25, min_cutoff=1.0, beta=0.05)
    noisy = truth + rng.normal(0, 1.0, size=(100, 68, 2))
    out = np.array([f(x) for x in noisy])
    jit_in = np.linalg.norm(np.diff(noisy, axis=0), axis=2).mean()
    jit_out = np.linalg.norm(np.diff(out[20:], axis=0), axis=2).mean()
    assert jit_out < 0.5 * jit_in
    # A point that goes missing comes back at its new position, not dragged from the old.
    f.reset()
    f(truth)
    gap = truth.copy()
    gap[0] = np.nan
    assert np.isnan(f(gap)[0]).all()
    moved = truth + 50
    assert np.abs(f(moved)[0] - moved[0]).max() < 1e-9


def test_follow_carries_a_correction_forward_and_stops_when_the_fit_fails(detector):
    frames = list(sample_frames()[:12])
    tracked = list(FaceTracker(detector).track(frames))
    # A hand correction on frame 2: the chin (points 6..10) moved 5 px down.
    corrected = tracked[2].points.copy()
    corrected[6:11, 1] += 5
    tracker = FaceTracker(detector)
    out = list(tracker.follow(frames[2:], corrected))
    assert [r.index for r in out] == list(range(1, 10))
    assert all(np.isfinite(r.points).all() and r.confidence > 0.5 for r in out)
    # The correction is carried forward: the chin sits about 5 px below the tracker's...
    for r in out:
        d = r.points - tracked[2 + r.index].points
        assert 3.5 < d[6:11, 1].mean() < 6.5, (r.index, d[6:11])
        # ...and the rest of the face follows the tracker (to a pixel or so).
        assert np.abs(np.delete(d, range(6, 11), 0)).mean() < 1.0
    # Frames where the face is gone end the re-tracking there.
    blank = frames[2:6] + [np.zeros_like(frames[0])] + frames[7:]
    cut = list(tracker.follow(blank, corrected))
    assert [r.index for r in cut] == [1, 2, 3]
    with pytest.raises(ValueError):
        list(tracker.follow(frames[:2], np.full((68, 2), np.nan)))
    assert list(tracker.follow([], corrected)) == []
