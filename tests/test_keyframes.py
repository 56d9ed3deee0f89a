"""Keyframed mode parameters: linear and ease ramps, held ends, the edit weight a keyed
parameter means, and a render that follows it (unedited at neutral, full at the far key)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tssw.keyframes import curve, edit_weight, keyed_mode_value


def test_linear_and_ease_ramps_hold_outside_the_keys():
    v = curve([(10, 1.0, "linear"), (20, 2.0, "ease"), (30, 1.5, "linear")], 40)
    np.testing.assert_allclose(v[:11], 1.0)
    np.testing.assert_allclose(v[15], 1.5)  # linear: halfway
    np.testing.assert_allclose(v[12], 1.2)
    assert v[22] > 2.0 - 0.5 * 0.2 * 1.0  # ease leaves a key slowly...
    np.testing.assert_allclose(v[25], 1.75)  # ...and is symmetric about the middle
    np.testing.assert_allclose(v[22], 2.0 - 0.5 * (3 * 0.2**2 - 2 * 0.2**3))
    np.testing.assert_allclose(v[30:], 1.5)
    assert curve([(5, 0.3, "ease")], 8).tolist() == [0.3] * 8


def test_edit_weight_scales_from_neutral():
    keys = [(0, 1.0, "linear"), (10, 1.5, "linear"), (20, 2.0, "linear")]
    assert keyed_mode_value("expression", "c", keys) == 2.0
    w = edit_weight("expression", "c", keys, 25)
    np.testing.assert_allclose(w[[0, 10, 20, 24]], [0.0, 0.5, 1.0, 1.0])
    w = edit_weight("beauty", "strength", [(0, 0.0, "ease"), (8, 0.6, "linear")], 10)
    np.testing.assert_allclose(w[[0, 8, 9]], [0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="one side"):
        edit_weight("expression", "c", [(0, 0.5, "linear"), (9, 1.5, "linear")], 10)
    with pytest.raises(ValueError, match="cannot be keyframed"):
        edit_weight("makeup", "detail", [(0, 0.5, "linear")], 10)
    with pytest.raises(ValueError, match="ramp"):
        curve([(0, 1.0, "bounce")], 3)


def test_render_follows_the_keyframed_weight(tmp_path):
    """A fade-in of c from 1 (neutral) to 1.8: frames before the ramp are the input's
    pixels, frames after it the full edit."""
    from tests.app_fixtures import SAMPLE
    from tssw.pipeline import render
    from tssw.video import open_video

    keys = [(10, 1.0, "ease"), (20, 1.8, "linear")]
    with open_video(SAMPLE) as r:
        n = r.info.frame_count
    w = edit_weight("expression", "c", keys, n)
    c = keyed_mode_value("expression", "c", keys)
    out_k, out_full = tmp_path / "keyed.mp4", tmp_path / "full.mp4"
    common = dict(mode="expression", params={"c": c}, method="mba", frame_range=(5, 26), crf=0)
    render(SAMPLE, out_k, edit_weight=w, **common)
    render(SAMPLE, out_full, **common)

    def changed(a, b) -> int:  # pixels an edit moved (the lossless codec's floor is < 8)
        ga, gb = (cv2.cvtColor(x, cv2.COLOR_BGR2GRAY).astype(int) for x in (a, b))
        return int(np.count_nonzero(np.abs(ga - gb) > 12))

    with open_video(out_k) as k, open_video(out_full) as f, open_video(SAMPLE) as src:
        # frame 7 (t = 2 in the outputs) is before the ramp: not edited at all
        assert changed(f.frame(2), src.frame(7)) > 40  # 60 px with a one-frame neutral shape
        assert changed(k.frame(2), src.frame(7)) < 10
        # frame 15 is on the ramp: edited, less than the full edit
        assert 10 < changed(k.frame(10), src.frame(15)) < changed(f.frame(10), src.frame(15))
        # frame 23 (t = 18) is past the last key: the full edit
        assert changed(k.frame(18), f.frame(18)) < 10
