"""Face replacement: DTW retiming, offset checks, and a real render on a derived clip."""

import numpy as np
import pytest

from tests._faces import mean_face, open_mouth, place
from tests._render_data import SAMPLE, sample_frames, write_clip
from tssw.modes.retiming import dtw_path, expression_features, retime


def _talking(openings):
    return np.array([place(open_mouth(mean_face(), a), 80, 0, (180, 150)) for a in openings])


def test_dtw_recovers_a_time_stretch():
    a = np.sin(np.linspace(0, 3 * np.pi, 40))[:, None]
    b = np.sin(np.linspace(0, 3 * np.pi, 80))[:, None]
    path = dtw_path(a, b)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (39, 79)
    assert (np.diff(path, axis=0) >= 0).all()
    # Each b frame pairs with the a frame at half its index (within one frame).
    first = {}
    for i, j in path:
        first.setdefault(j, i)
    err = [abs(first[j] - j / 79 * 39) for j in range(80)]
    assert max(err) <= 1.5


def test_retime_matches_expressions_across_people():
    openings = 0.3 * np.abs(np.sin(np.linspace(0, 4 * np.pi, 60)))
    target = _talking(openings)
    # The source is another face (wider, bigger, elsewhere) saying it half as fast.
    other = mean_face() * [1.1, 1.0]
    src = np.array([place(open_mouth(other, a), 120, 10, (300, 200))
                    for a in 0.3 * np.abs(np.sin(np.linspace(0, 4 * np.pi, 120)))])  # fmt: skip
    s = retime(src, target)
    assert (np.diff(s) >= 0).all()
    feats_t = expression_features(target)[:, :40]
    feats_s = expression_features(src)[s][:, :40]
    assert np.abs(feats_s - feats_t).mean() < 0.15 * np.abs(feats_t).mean() + 1e-3


def test_offset_must_be_covered():
    pts = _talking(np.zeros(30))
    np.testing.assert_array_equal(retime(pts, pts[:20], offset=5), np.arange(5, 25))
    with pytest.raises(ValueError, match="need source frames"):
        retime(pts[:20], pts, offset=0)
    with pytest.raises(ValueError, match="no frame with a face"):
        retime(pts * np.nan, pts)


def test_render_replacement_on_a_real_clip(tmp_path, monkeypatch):
    from tssw.pipeline import render
    from tssw.video import open_video

    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))
    # A different-looking source made with a real codec: the sample mirrored and recoloured.
    # (Its tone is matched to the target's, so what shows is its texture: a dark moustache
    # and brows painted on, symmetric about the face so mirroring cannot hide them.)
    src_frames = [np.ascontiguousarray(f[:, ::-1] * np.array([0.8, 0.9, 1.15])).clip(0, 255)
                  .astype(np.uint8) for f in sample_frames(50)]  # fmt: skip
    for f in src_frames:
        f[176:184, 163:197] = (30, 30, 40)
        f[138:144, 152:172] = (30, 30, 40)
        f[138:144, 188:208] = (30, 30, 40)
    source = write_clip(tmp_path / "source.mp4", src_frames)
    out = tmp_path / "rep.mp4"
    stats = render(SAMPLE, out, "replacement", {"source": source}, frame_range="0:40")
    assert stats["faces"] >= 38
    with open_video(out) as r:
        got = [f for _, f in r.frames()]
    original = sample_frames(40)
    face_diff = np.mean([np.abs(g[130:200, 150:210].astype(float) - o[130:200, 150:210]).mean()
                         for g, o in zip(got, original, strict=True)])  # fmt: skip
    corner_diff = np.mean([np.abs(g[:40, :60].astype(float) - o[:40, :60]).mean()
                           for g, o in zip(got, original, strict=True)])  # fmt: skip
    assert face_diff > 2.5 * corner_diff and corner_diff < 3
    # No pulsing: the face's mean lightness follows the target's from frame to frame.
    lum = lambda fs: np.array([f[120:200, 140:220].mean() for f in fs])  # noqa: E731
    d = np.diff(lum(got)) - np.diff(lum(original))
    assert np.abs(d).max() < 4.0
    with pytest.raises(ValueError, match="need source frames"):
        render(SAMPLE, tmp_path / "x.mp4", "replacement", {"source": source, "offset": 0})
    assert not (tmp_path / "x.mp4").exists()


def test_report_says_how_the_source_was_retimed():
    from types import SimpleNamespace

    from tssw.modes import Clip, make_mode

    target = _talking(0.3 * np.abs(np.sin(np.linspace(0, 2 * np.pi, 20))))
    source = _talking(0.3 * np.abs(np.sin(np.linspace(0, 2 * np.pi, 30))))
    video = SimpleNamespace(width=360, height=288)
    seq = SimpleNamespace(points=source, forehead=None, video=video)
    for offset, mean, lo, hi in ((4, 4.0, 4, 4), (None, None, None, None)):
        mode = make_mode("replacement", source=str(SAMPLE), offset=offset)
        mode.attach_landmarks(str(SAMPLE), seq)
        mode.prepare(Clip(target, None, (288, 360)))
        rep = mode.report()
        off = mode.map - np.arange(20)
        assert rep["retime_mean_offset"] == pytest.approx(off.mean())
        assert (rep["retime_min_offset"], rep["retime_max_offset"]) == (off.min(), off.max())
        if mean is not None:
            assert rep["retime_mean_offset"] == mean and (lo, hi) == (off.min(), off.max())
            assert "fixed offset: mean offset +4.0 frames (range +4 .. +4)" in rep["retime_note"]
        else:
            assert "DTW" in rep["retime_note"]
        assert rep["source_mirrored"] is False
