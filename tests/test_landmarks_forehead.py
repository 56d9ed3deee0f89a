"""Forehead points: placement, the paper's brow rule, the similarity default, re-placement."""

import numpy as np
import pytest

from tests._landmark_data import sample_frames
from tssw.errors import LandmarkError
from tssw.landmarks import DlibDetector
from tssw.landmarks.forehead import auto_forehead, place_forehead, propagate_forehead
from tssw.landmarks.layout import mean_shape68
from tssw.landmarks.similarity import apply_similarity, similarity_from_params


def moving_face(t=30):
    """A face shape under a smooth similarity motion: (T, 68, 2) points, (T, 2, 3) motions."""
    base = mean_shape68() * 80 + np.array([200.0, 180.0])
    mats, pts = [], []
    for i in range(t):
        s = 1.0 + 0.1 * np.sin(i / 8)
        a = 0.15 * np.sin(i / 6)
        c = np.array([200.0, 180.0])
        # Rotate/scale about the face centre, then translate.
        m = similarity_from_params(s, a, 0, 0)
        m[:, 2] = c - m[:, :2] @ c + np.array([2.0 * i, np.sin(i / 5) * 10])
        mats.append(m)
        pts.append(apply_similarity(m, base))
    return np.array(pts), np.array(mats)


def test_placement_is_above_the_brows_on_a_real_face():
    face = DlibDetector().detect(sample_frames()[0])[0]
    fh = place_forehead(face.points)
    assert fh.shape == (7, 2)
    brow_top = face.points[17:27, 1].min()
    eye_dist = np.linalg.norm(face.points[45] - face.points[36])
    assert (fh[:, 1] < brow_top).all()  # above the brows (y down)
    assert fh[3, 1] > brow_top - 1.5 * eye_dist  # but not above the head
    assert np.all(np.diff(fh[:, 0]) > 0)  # ordered across the forehead
    assert fh[0, 0] >= face.points[17, 0] - 0.1 * eye_dist
    assert fh[6, 0] <= face.points[26, 0] + 0.1 * eye_dist


def _truth(mats, f0):
    first = np.linalg.inv(np.vstack([mats[0], [0, 0, 1]]))
    return np.array([apply_similarity((np.vstack([m, [0, 0, 1]]) @ first)[:2], f0) for m in mats])


def test_similarity_propagation_follows_a_similarity_motion():
    pts, mats = moving_face()
    f0 = place_forehead(pts[0])
    fh = propagate_forehead(pts, {0: f0}, method="similarity", smooth=0)
    np.testing.assert_allclose(fh, _truth(mats, f0), atol=1e-6)


def test_smoothing_removes_landmark_noise_from_the_motion():
    pts, mats = moving_face(60)
    noisy = pts + np.random.default_rng(0).normal(0, 1.0, pts.shape)
    f0 = place_forehead(pts[0])
    truth = _truth(mats, f0)
    raw = propagate_forehead(noisy, {0: f0}, smooth=0)
    smooth = propagate_forehead(noisy, {0: f0}, smooth=1.5)
    err_raw = np.sqrt(((raw - truth)[1:] ** 2).mean())
    err_smooth = np.sqrt(((smooth - truth)[1:] ** 2).mean())
    assert err_smooth < 0.95 * err_raw, (err_raw, err_smooth)  # measured 1.43 vs 1.64 px
    # On a still face the gain is larger (no motion to blur): measured 0.92 vs 1.30 px.
    still = np.repeat(pts[:1], 60, axis=0)
    noisy = still + np.random.default_rng(1).normal(0, 1.0, still.shape)
    raw = propagate_forehead(noisy, {0: f0}, smooth=0)
    smooth = propagate_forehead(noisy, {0: f0}, smooth=1.5)
    assert np.sqrt(((smooth - f0) ** 2)[1:].mean()) < 0.8 * np.sqrt(((raw - f0) ** 2)[1:].mean())


def test_paper_rule_adds_the_brow_midpoint_displacement():
    pts, _ = moving_face()
    f0 = place_forehead(pts[0])
    fh = propagate_forehead(pts, {0: f0}, method="brow")
    mid = 0.5 * (pts[:, 21] + pts[:, 22])
    np.testing.assert_allclose(fh, f0[None] + (mid - mid[0])[:, None, :], atol=1e-9)
    # Under rotation and scale it is off, which the similarity default is not.
    sim = propagate_forehead(pts, {0: f0}, method="similarity", smooth=0)
    assert np.abs(fh - sim).max() > 3.0


def test_hand_placement_is_kept_and_followed_later():
    pts, _ = moving_face()
    f0 = place_forehead(pts[0])
    moved = place_forehead(pts[10]) + np.array([0.0, -15.0])  # the user drags them up
    fh = propagate_forehead(pts, {0: f0, 10: moved}, smooth=0)
    np.testing.assert_allclose(fh[10], moved)
    auto = propagate_forehead(pts, {0: f0}, smooth=0)
    np.testing.assert_allclose(fh[:10], auto[:10])  # earlier frames unchanged
    assert np.all(fh[11:, :, 1] < auto[11:, :, 1] - 10)  # later frames follow the new place


def test_missing_frames_and_bad_anchors():
    pts, _ = moving_face(12)
    pts[5] = np.nan
    fh = auto_forehead(pts)
    assert np.isnan(fh[5]).all() and np.isfinite(fh[[4, 6]]).all()
    with pytest.raises(LandmarkError, match="frame 5"):
        propagate_forehead(pts, {5: fh[4]})
    with pytest.raises(ValueError):
        propagate_forehead(pts, {})
    assert np.isnan(auto_forehead(np.full((3, 68, 2), np.nan))).all()


def test_sequence_editing_and_anchor_round_trip(tmp_path):
    from fractions import Fraction

    from tssw.landmarks.io import load_json, save_json
    from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity

    pts, _ = moving_face(20)
    seq = LandmarkSequence(VideoIdentity("clip.mp4", 640, 480, 20, Fraction(25)), pts.copy())
    seq.refresh_forehead()
    assert seq.forehead_anchors == [0] and np.isfinite(seq.forehead).all()
    auto = seq.forehead.copy()
    seq.set_forehead(8, seq.forehead[8] + [0.0, -12.0])
    assert seq.forehead_anchors == [0, 8]
    np.testing.assert_allclose(seq.forehead[:8], auto[:8])
    assert np.all(seq.forehead[9:, :, 1] < auto[9:, :, 1] - 8)
    fixed = pts[5] + 1.0
    seq.set_points(5, fixed)
    assert seq.corrected[5] and not seq.corrected[4]
    np.testing.assert_allclose(seq.points[5], fixed)
    path = str(tmp_path / "lm.json")
    save_json(seq, path)
    back = load_json(path)
    assert back.forehead_anchors == [0, 8] and back.corrected[5]
    np.testing.assert_allclose(back.forehead, seq.forehead, atol=1e-3)
    with pytest.raises(LandmarkError):
        LandmarkSequence(seq.video, pts, forehead_anchors=[25])
