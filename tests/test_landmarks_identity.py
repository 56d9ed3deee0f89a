"""Re-acquisition by identity, small faces, shot cuts and covered face parts, on real faces.

Two real people: the bundled GRID speaker (``resources/sample``) and the LFPW face of
``resources/faces``; the second person's crop is pasted into the frames where a test needs
another face, so the detector, shape predictor and face descriptor all see real faces.
"""

import functools
import os

import cv2
import numpy as np
import pytest

from tests._landmark_data import ROOT, sample_frames
from tssw.landmarks import DlibDetector, FaceTracker
from tssw.landmarks.io import load_json, read_pts, save_json
from tssw.landmarks.occlusion import PARTS, REGIONS
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
from tssw.temporal import Gallery, detect_cuts, distance, face_descriptor

OTHER = os.path.join(ROOT, "resources", "faces", "lfpw_image_0001.png")


@pytest.fixture(scope="module")
def detector():
    return DlibDetector()


@functools.cache
def other_face(width: int = 150) -> np.ndarray:
    """The LFPW person's head, about ``width`` px wide (BGR crop)."""
    img = cv2.imread(OTHER)
    pts = read_pts(OTHER[:-4] + ".pts")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = 0.35 * (hi - lo)
    x0, y0 = (lo - m).astype(int).clip(0)
    x1, y1 = (hi + m).astype(int)
    crop = img[y0:y1, x0:x1]
    f = width / crop.shape[1]
    return cv2.resize(crop, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)


def paste(frame: np.ndarray, patch: np.ndarray, x: int, y: int) -> np.ndarray:
    out = frame.copy()
    out[y : y + patch.shape[0], x : x + patch.shape[1]] = patch
    return out


def wide(frame: np.ndarray, x: int) -> np.ndarray:
    """The sample frame (360 x 288) placed at column ``x`` of a 640 x 288 grey canvas."""
    out = np.full((288, 640, 3), 128, np.uint8)
    out[:, x : x + 360] = frame
    return out


def test_descriptor_tells_the_two_people_apart(detector):
    a0, a1 = sample_frames()[0], sample_frames()[60]
    b = np.full((300, 300, 3), 128, np.uint8)
    b = paste(b, other_face(), 70, 40)
    da0 = face_descriptor(a0, detector.detect(a0)[0].points)
    da1 = face_descriptor(a1, detector.detect(a1)[0].points)
    db = face_descriptor(b, detector.detect(b)[0].points)
    assert da0.shape == (128,)
    assert distance(da0, da1) < 0.45 < 0.6 < distance(da0, db)
    g = Gallery()
    g.add(da0)
    assert g.distance(da1) < 0.45 and g.distance(db) > 0.6


def test_other_person_never_takes_the_chosen_track_and_it_is_reacquired(detector):
    s = sample_frames()
    a = [wide(s[i], 0) for i in range(10)]  # the speaker alone, on the left
    b = [paste(np.full((288, 640, 3), 128, np.uint8), other_face(), 420, 60)] * 8
    c = [wide(s[i], 280) for i in range(20, 30)]  # the speaker back, on the right
    tracker = FaceTracker(detector)
    res = list(tracker.track(a + b + c))
    assert [r.track_id for r in res[:10]] == [0] * 10
    # The other person alone in the frame: a new track, not the chosen one (the position
    # rule alone would have handed it track 0: a single face, nobody tracked).
    assert all(r.track_id == -1 and np.isnan(r.points).all() for r in res[10:18])
    assert all(1 in r.faces for r in res[10:18])
    # The speaker is found again at once, elsewhere, under his own id.
    assert [r.track_id for r in res[18:]] == [0] * 10
    assert res[18].points[:, 0].mean() > 400
    assert tracker.stats["reacquisitions"] == 1


def test_poster_beside_the_face_is_not_followed_while_the_face_is_away(detector):
    s = sample_frames()
    poster = other_face(120)
    frames = []
    for i in range(24):
        f = wide(s[i], 0) if not 8 <= i < 16 else np.full((288, 640, 3), 128, np.uint8)
        frames.append(paste(f, poster, 480, 80))
    tracker = FaceTracker(detector)
    res = list(tracker.track(frames))
    assert all(r.track_id == 0 and r.points[:, 0].max() < 360 for r in res[:8])
    assert all(r.track_id == -1 for r in res[8:16])
    assert all(r.track_id == 0 and r.points[:, 0].max() < 360 for r in res[16:])
    assert all(len(r.faces) == 2 for r in res[16:])  # the poster is its own track
    # Identity costs a descriptor per new track and check, never one per frame.
    assert tracker.stats["descriptors"] <= 8


def test_small_face_in_a_portrait_phone_frame_is_found(detector):
    crop = sample_frames()[5][30:280, 60:300]  # face box about 130 px in the sample
    small = cv2.resize(crop, None, fx=0.85, fy=0.85, interpolation=cv2.INTER_AREA)
    frame = np.full((1920, 1080, 3), 90, np.uint8)
    frame = paste(frame, small, 600, 1200)
    assert detector.detect(frame) == []  # the fast scale (640 px) cannot see it
    faces = detector.detect_fine(frame)
    assert len(faces) == 1 and 95 < faces[0].bbox[2] - faces[0].bbox[0] < 130
    res = list(FaceTracker(detector).track([frame] * 3))
    assert all(r.track_id == 0 for r in res)


def test_face_under_80px_in_a_small_frame_needs_upsampling(detector):
    crop = sample_frames()[5][30:280, 60:300]
    tiny = cv2.resize(crop, None, fx=0.4, fy=0.4, interpolation=cv2.INTER_AREA)
    frame = paste(np.full((360, 640, 3), 90, np.uint8), tiny, 300, 150)
    assert detector.detect(frame) == []
    faces = detector.detect_fine(frame)
    assert len(faces) == 1 and faces[0].bbox[2] - faces[0].bbox[0] < 80


def _second_shot(n: int) -> list[np.ndarray]:
    """A different real shot: the LFPW face panning slowly across a 360 x 288 frame."""
    head = other_face(170)
    bg = np.full((288, 360, 3), (40, 90, 60), np.uint8)
    return [paste(bg, head, 80 + i, 20) for i in range(n)]


def test_cut_between_two_shots_is_found_and_restarts_tracking(detector):
    frames = list(sample_frames()) + _second_shot(20)
    assert detect_cuts(sample_frames()) == []  # one shot: no cut
    assert detect_cuts(frames) == [75]
    tracker = FaceTracker(detector, every=1000)
    res = list(tracker.track(frames))
    assert tracker.stats["cuts"] == [75]
    assert res[75].cut and not any(r.cut for r in res[:75])
    assert 1 in res[75].faces  # detected on the cut frame itself (every=1000)
    # No track carries across the cut: the second shot's face is another person.
    assert all(r.track_id == 0 for r in res[:75])
    assert all(r.track_id == -1 and 1 in r.faces for r in res[75:])


def _occluded(frames, points, span):
    """Frames with a patch of another person's cheek over the mouth in ``span``."""
    img = cv2.imread(OTHER)
    pts = read_pts(OTHER[:-4] + ".pts")
    x0, x1 = int(pts[[1, 2, 3], 0].max() + 3), int(pts[[31, 48], 0].min() - 2)
    y0, y1 = int(pts[[40, 41], 1].max() + 5), int(pts[[48, 3], 1].min())
    skin = img[y0:y1, x0:x1]
    out = [f.copy() for f in frames]
    for i in span:
        m = points[i][48:60]
        c = m.mean(axis=0)
        w, h = 1.7 * np.ptp(m[:, 0]), 2.4 * np.ptp(m[:, 1])
        patch = cv2.resize(skin, (int(w), int(h)))
        out[i] = paste(out[i], patch, int(c[0] - w / 2), int(c[1] - h / 2))
    return out


def test_hand_over_the_mouth_lowers_the_mouth_confidence_only(detector):
    clean = list(FaceTracker(detector).track(sample_frames()))
    span = range(30, 50)
    frames = _occluded(sample_frames(), [r.points for r in clean], span)
    tracker = FaceTracker(detector)
    res = list(tracker.track(frames))
    assert tracker.stats["cuts"] == []  # a hand coming in is not a new shot
    pc = np.array([r.point_confidence for r in res])  # (T, 68)
    mouth = pc[:, list(REGIONS["mouth"])].min(axis=1)
    upper = pc[:, list(REGIONS["eyes"] + REGIONS["brows"] + REGIONS["nose"])].min(axis=1)
    frame_conf = np.array([r.confidence for r in res])
    assert (frame_conf[list(span)] > 0.5).all()  # the frame's own score does not see it
    assert (mouth[list(span)] < 0.5).mean() >= 0.6
    assert (upper[list(span)] >= 0.5).all()
    outside = [i for i in range(75) if i not in span]
    assert (mouth[outside] >= 0.5).mean() >= 0.95
    # Without the occluder, no part of the talking face is reported covered.
    pc_clean = np.array([r.point_confidence for r in clean])
    assert (pc_clean >= 0.5).all(axis=1).mean() >= 0.95
    assert pc.shape == (75, 68) and (pc <= frame_conf[:, None] + 1e-9).all()
    assert sorted(i for p in PARTS.values() for i in p) == list(range(68))


def test_point_confidence_and_cuts_are_saved_and_old_files_load(tmp_path):
    t = 5
    video = VideoIdentity("clip.mp4", 360, 288, t, 25)
    pts = np.random.default_rng(1).uniform(0, 200, (t, 68, 2))
    conf = np.array([1.0, 0.9, 0.8, 0.7, 0.6])
    pc = np.repeat(conf[:, None], 68, axis=1)
    pc[2, 48:68] = 0.1
    seq = LandmarkSequence(video, pts, conf, point_confidence=pc, cuts=[3])
    path = str(tmp_path / "lm.json")
    save_json(seq, path)
    back = load_json(path)
    assert back.cuts == [3]
    assert np.allclose(back.point_confidence, pc, atol=1e-3)
    # An older file: neither field; points get the frame's confidence, there is no cut.
    import json

    with open(path) as fh:
        doc = json.load(fh)
    del doc["cuts"]
    for f in doc["frames"]:
        f.pop("point_confidence", None)
    with open(path, "w") as fh:
        json.dump(doc, fh)
    old = load_json(path)
    assert old.cuts == [] and np.allclose(old.point_confidence, conf[:, None])


def _write(path, frames, rate=25):
    import av

    h, w = frames[0].shape[:2]
    with av.open(str(path), "w") as out:
        vs = out.add_stream("libx264", rate=rate)
        vs.width, vs.height, vs.pix_fmt = w, h, "yuv420p"
        for i, f in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(f, format="bgr24")
            frame.pts = i
            for p in vs.encode(frame):
                out.mux(p)
        for p in vs.encode(None):
            out.mux(p)
    return path


def test_landmarks_command_reports_cuts_and_reacquisition(tmp_path, capsys):
    from tssw.cli import main

    s = sample_frames()
    gone = [np.full_like(s[0], 128)] * 6  # the speaker leaves (a grey frame), comes back
    frames = list(s[:30]) + gone + list(s[36:60]) + _second_shot(15)
    clip = _write(tmp_path / "two_shots.mp4", frames)
    out = tmp_path / "lm.json"
    assert main(["landmarks", str(clip), "-o", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    seq = load_json(str(out))
    # The grey frames start a shot and so does the speaker's return; the LFPW shot too.
    assert seq.cuts == [30, 36, 60]
    assert seq.found[:30].all() and not seq.found[30:36].any() and seq.found[36:60].all()
    assert not seq.found[60:].any()  # another person: not the chosen track
    assert seq.meta["reacquisitions"] == 1
    assert seq.point_confidence.shape == (75, 68)
    assert "75 frames, face in 54 (21 without)" in err
    assert "1 re-acquisitions, 3 cuts (at 30, 36, 60)" in err
