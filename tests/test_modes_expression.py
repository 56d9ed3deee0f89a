"""Expression mode: the factor c scales the mouth and chin offsets in the neutral pose."""

import numpy as np
import pytest

from tests._faces import mean_face, open_mouth, place
from tssw.modes import pose
from tssw.modes.base import Clip, find_neutral
from tssw.modes.expression import ExpressionMode, ExpressionParams, scale_expression


def _clip():
    base = mean_face()
    frames = [
        place(open_mouth(base, a), 80 + 5 * i, 3 * i, (180 + 4 * i, 150))
        for i, a in enumerate([0.25, 0.1, 0.0, 0.3, 0.15])
    ]
    return Clip(points=np.array(frames), forehead=None, size=(288, 360)), base


def test_c_one_returns_points_exactly():
    clip, _ = _clip()
    mode = ExpressionMode(ExpressionParams(c=1.0))
    mode.prepare(clip)
    for t in range(clip.n_frames):
        Q = clip.control_points(t)
        assert np.array_equal(mode.targets(t, Q), Q)


def test_offset_is_scaled_in_the_frame_pose():
    clip, base = _clip()
    mode = ExpressionMode(ExpressionParams(c=1.5))
    mode.prepare(clip)
    assert mode.neutral == 2  # the closed-mouth frame
    t = 3  # mouth open by 0.3, scale 95 px, rotated 9 degrees
    Q = clip.control_points(t)
    P = mode.targets(t, Q)
    # The chin tip (8) and the lower-lip centre (57) were dropped by 0.3 in the face frame:
    # 1.5x exaggeration adds another 0.15 of it along the face's rotated vertical axis.
    a = np.deg2rad(9.0)
    down = 95.0 * np.array([-np.sin(a), np.cos(a)])
    for i in (8, 57):
        np.testing.assert_allclose(P[i] - Q[i], 0.15 * down, atol=1e-6)
    # Stable points, eyes, brows and the nose never move.
    untouched = np.r_[pose.STABLE68, pose.BROWS, pose.EYES, 0, 16]
    np.testing.assert_allclose(P[untouched], Q[untouched], atol=1e-9)


def test_c_below_one_neutralizes():
    clip, _ = _clip()
    mode = ExpressionMode(ExpressionParams(c=0.5))
    mode.prepare(clip)
    P = mode.targets(0, clip.control_points(0))
    assert pose.mouth_openness(P) == pytest.approx(
        0.5 * pose.mouth_openness(clip.points[0]), rel=0.05
    )


def test_missing_face_passes_through():
    clip, _ = _clip()
    clip.points[1] = np.nan
    mode = ExpressionMode(ExpressionParams(c=1.3))
    mode.prepare(clip)
    assert np.isnan(mode.targets(1, clip.control_points(1))).all()


def test_find_neutral_skips_blinks_and_missing_frames():
    base = mean_face()
    blink = base.copy()
    blink[[37, 38, 43, 44], 1] += 0.12  # eyelids closed: upper lids down onto lower ones
    frames = np.array([open_mouth(base, 0.2), blink, base * np.nan, base, open_mouth(base, 0.1)])
    frames[1] = open_mouth(blink, 0.0)
    assert find_neutral(frames) == 3


@pytest.mark.parametrize("c", [0.0, -1.0, 3.5, float("nan")])
def test_bad_c_is_rejected_by_name(c):
    with pytest.raises(ValueError, match="^c must be in"):
        ExpressionParams(c=c)


def test_user_neutral_frame_is_used_and_checked():
    clip, _ = _clip()
    mode = ExpressionMode(ExpressionParams(c=1.2, neutral=4))
    mode.prepare(clip)
    assert mode.neutral == 4
    with pytest.raises(ValueError, match="neutral frame must be in"):
        ExpressionMode(ExpressionParams(neutral=9)).prepare(clip)


def test_scale_expression_is_pose_invariant():
    base = mean_face()
    Q = open_mouth(base, 0.2)
    P0 = scale_expression(Q, base, 1.4)
    Qm, Pm = place(Q, 120, -20, (300, 200)), place(P0, 120, -20, (300, 200))
    np.testing.assert_allclose(
        scale_expression(Qm, place(base, 60, 10, (50, 60)), 1.4), Pm, atol=1e-6
    )
