"""tssw.temporal: zero-lag face-aligned smoothing, gap bridging and fades."""

from __future__ import annotations

import numpy as np
import pytest

from tssw.landmarks.layout import mean_shape68
from tssw.temporal import plan_track, smooth_points
from tssw.temporal.localpoly import noise_sigma, smooth_track, smooth_track_adaptive


def _moving_face(T=150, seed=0, noise=1.0, turn_at=None):
    """A mean face 120 px wide swaying, turning and zooming, with white detector noise."""
    rng = np.random.default_rng(seed)
    base = mean_shape68() * 120
    t = np.arange(T)
    ang = 0.08 * np.sin(2 * np.pi * t / 56)
    scale = 1 + 0.03 * np.sin(2 * np.pi * t / 70)
    off = np.stack(
        [320 + 35 * np.sin(2 * np.pi * t / 64), 240 + 12 * np.sin(2 * np.pi * t / 48)], 1
    )
    if turn_at is not None:  # a fast turn: 40 px and 12 degrees within 8 frames
        r = 0.5 - 0.5 * np.cos(np.pi * np.clip((t - turn_at) / 8, 0, 1))
        ang = ang + np.deg2rad(12) * r
        off = off + np.stack([40 * r, 0 * r], 1)
    c, s = np.cos(ang) * scale, np.sin(ang) * scale
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], 1)
    truth = np.einsum("tij,kj->tki", R, base) + off[:, None]
    return truth, truth + rng.normal(0, noise, truth.shape)


def test_local_polynomial_has_no_lag_on_polynomial_motion():
    t = np.arange(80, dtype=float)
    x = np.stack([3 + 0.5 * t, 0.02 * t**2], 1)[:, None, :]  # velocity and acceleration
    for h in (1.5, 4.0):
        np.testing.assert_allclose(smooth_track(x, h), x, atol=1e-8)
    np.testing.assert_allclose(smooth_track_adaptive(x), x, atol=1e-8)


def test_local_polynomial_removes_white_noise_and_interpolates_missing():
    rng = np.random.default_rng(1)
    T = 300
    truth = np.stack([10 * np.sin(2 * np.pi * np.arange(T) / 80)] * 2, 1)[:, None, :]
    x = truth + rng.normal(0, 1, truth.shape)
    assert abs(noise_sigma(x)[0] - 1.0) < 0.15
    y = smooth_track_adaptive(x)
    jit_raw = np.sqrt(np.mean(np.diff(x - truth, axis=0) ** 2))
    jit = np.sqrt(np.mean(np.diff(y - truth, axis=0) ** 2))
    assert jit < jit_raw / 8
    w = np.ones((T, 1))
    w[100:110] = 0  # ten frames without the point: filled from both sides
    x2 = x.copy()
    x2[100:110] = 1e6  # garbage that must not leak in
    y2 = smooth_track_adaptive(x2, weights=w)
    assert np.abs(y2[100:110] - truth[100:110]).max() < 1.5


def test_a_one_frame_outlier_is_rejected():
    x = np.zeros((60, 1, 2))
    x[30] = 50.0
    y = smooth_track(x, 3.0)
    assert np.abs(y).max() < 0.5


def test_face_aligned_smoothing_beats_raw_and_gaussian_on_a_moving_head():
    from scipy.ndimage import gaussian_filter1d

    truth, noisy = _moving_face()
    out, plan = smooth_points(noisy, 25.0)
    assert plan.runs == [(0, len(truth))]

    def jitter(p):
        return np.sqrt(np.mean(np.sum(np.diff(p - truth, axis=0) ** 2, axis=2)))

    gauss = gaussian_filter1d(noisy, 2.0, axis=0, mode="nearest")
    assert jitter(out) < jitter(noisy) / 6
    assert jitter(out) < 0.7 * jitter(gauss)
    assert np.sqrt(np.mean((out - truth) ** 2)) < np.sqrt(np.mean((noisy - truth) ** 2)) / 2


def test_fast_turn_is_followed_without_lag_or_overshoot():
    truth, noisy = _moving_face(T=120, turn_at=60, noise=0.5)
    out, _ = smooth_points(noisy, 25.0)
    err = np.linalg.norm(out - truth, axis=2).max(axis=1)
    # around the turn the error stays of the order of the noise (no lag of the 40 px move)
    assert err[55:75].max() < 3.0


def test_mouth_snapping_open_is_not_smeared():
    truth, noisy = _moving_face(T=100, noise=0.4)
    lower = np.r_[5:12, 55:60]
    truth[50:, lower, 1] += 12.0  # the jaw drops 12 px at frame 50
    noisy[50:, lower, 1] += 12.0
    out, _ = smooth_points(noisy, 25.0)
    # two frames before the drop the jaw is still closed, two after it is open
    assert np.abs(out[48, lower, 1] - truth[48, lower, 1]).max() < 3.0
    assert np.abs(out[52, lower, 1] - truth[52, lower, 1]).max() < 3.0


def test_gaps_are_bridged_short_and_faded_long_never_across_a_cut():
    fps = 25.0
    has = np.ones(200, bool)
    has[40:45] = False  # 0.2 s dropout: bridged
    has[100:140] = False  # 1.6 s: the face left
    plan = plan_track(has, fps, cuts=[170])
    assert plan.bridged[40:45].all() and plan.bridged.sum() == 5
    assert plan.runs == [(0, 100), (140, 170), (170, 200)]
    w = plan.weight
    assert (w[100:140] == 0).all()
    assert 0 < w[99] < 0.5 and 0 < w[140] < 0.5  # faded out and in, not switched
    assert w[170] == 1.0  # a cut starts at full strength
    jumps = np.abs(np.diff(w))
    jumps[169] = 0  # the cut itself
    assert jumps.max() <= 0.5


def test_smoothing_bridges_a_short_dropout_with_interpolated_points():
    truth, noisy = _moving_face(T=100)
    noisy[50:55] = np.nan
    out, plan = smooth_points(noisy, 25.0)
    assert plan.bridged[50:55].all()
    assert np.isfinite(out[50:55]).all()
    assert np.linalg.norm(out[50:55] - truth[50:55], axis=2).max() < 3.0


def test_low_confidence_points_are_bridged_not_followed():
    truth, noisy = _moving_face(T=100, noise=0.5)
    mouth = np.r_[48:68]
    conf = np.ones((100, 68))
    conf[40:60, mouth] = 0.1  # a hand over the mouth: the fit lands on the fingers
    noisy[40:60, mouth] += 15.0
    out, _ = smooth_points(noisy, 25.0, confidence=conf)
    assert np.linalg.norm(out[40:60, mouth] - truth[40:60, mouth], axis=2).max() < 4.0


@pytest.mark.parametrize("method", ["smooth", "mba"])
def test_frame_renderer_single_frames_equal_the_sequential_render(method):
    """A preview of any frame (rendered alone) equals the export's frame, bit for bit."""
    from tests._render_data import SAMPLE, FrameList
    from tssw.modes import make_mode
    from tssw.pipeline import FrameRenderer, _loop, clip_landmarks, prepare_clip
    from tssw.video import open_video

    seq = clip_landmarks(SAMPLE)
    with open_video(str(SAMPLE)) as reader:
        info = reader.info
        clip, report = prepare_clip(seq, (info.height, info.width), float(info.fps), method)
        mode = make_mode("expression", c=1.5)
        mode.prepare(clip)
        out = FrameList()
        _loop(reader, out, FrameRenderer(clip, mode, method), 20, 30, None, None)
        frames = dict(reader.frames(20, 30))
    for t in (27, 21, 25):
        alone = FrameRenderer(clip, mode, method)
        got, edited = alone.render(t, frames[t])
        assert edited
        assert np.array_equal(got, out.frames[t - 20])
    assert report["detected"] == len(seq)
