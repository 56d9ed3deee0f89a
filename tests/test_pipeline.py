"""The render pipeline on the bundled sample: real detector, real codecs, real warper."""

import os

import numpy as np
import pytest

from tests._render_data import SAMPLE, FrameList, sample_frames, write_clip
from tssw.errors import Cancelled, LandmarkError, OutputError, VideoError
from tssw.modes import Clip, make_mode
from tssw.pipeline import FrameRenderer, _loop, clip_landmarks, render


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    d = tmp_path_factory.mktemp("lmcache")
    old = os.environ.get("TSSW_CACHE")
    os.environ["TSSW_CACHE"] = str(d)
    yield d
    if old is None:
        del os.environ["TSSW_CACHE"]
    else:
        os.environ["TSSW_CACHE"] = old


@pytest.fixture(scope="module")
def seq(cache):
    return clip_landmarks(SAMPLE)


def _run_loop(path, seq, mode, a=0, b=None):
    from tssw.video import open_video

    with open_video(path) as reader:
        info = reader.info
        b = info.frame_count if b is None else b
        forehead = seq.forehead if np.isfinite(seq.forehead).any() else None
        clip = Clip(seq.points, forehead, (info.height, info.width))
        mode.prepare(clip)
        out = FrameList()
        stats = _loop(reader, out, FrameRenderer(clip, mode, "tssw", 0.8, 1.0), a, b, None, None)
        return out.frames, stats


def test_landmarks_found_and_cached(cache, seq):
    assert seq.found.mean() > 0.95
    assert np.isfinite(seq.forehead[seq.found]).all()
    assert len(list(cache.glob("*.json"))) == 1
    again = clip_landmarks(SAMPLE)
    # the render that tracked got exactly what every later render gets from the cache (the
    # file's 1/1000 px): a rounding difference used to move discrete choices downstream
    for name in ("points", "forehead", "confidence", "point_confidence"):
        np.testing.assert_array_equal(getattr(again, name), getattr(seq, name), err_msg=name)


def test_c_one_leaves_every_frame_bit_exact(seq):
    frames, stats = _run_loop(SAMPLE, seq, make_mode("expression", c=1.0))
    original = sample_frames()
    assert stats["faces"] == len(original)
    for got, want in zip(frames, original, strict=True):
        assert np.array_equal(got, want)


def test_expression_moves_only_the_face(seq):
    frames, _ = _run_loop(SAMPLE, seq, make_mode("expression", c=1.8), 30, 45)
    original = sample_frames(45)[30:]
    changed = [
        np.abs(g.astype(int) - w).max(axis=2) > 2 for g, w in zip(frames, original, strict=True)
    ]
    assert max(c.sum() for c in changed) > 100  # the mouth visibly moved somewhere
    x0, y0 = np.nanmin(seq.points[30:45], axis=(0, 1)) - 40
    x1, y1 = np.nanmax(seq.points[30:45], axis=(0, 1)) + 40
    for c in changed:
        ys, xs = np.nonzero(c)
        assert xs.min() >= x0 and xs.max() <= x1 and ys.min() >= y0 and ys.max() <= y1


def test_frames_without_a_face_pass_through(tmp_path, seq):
    frames = sample_frames(40)
    for i in range(15, 25):
        frames[i] = np.full_like(frames[i], 90)  # a grey frame: no face
    path = write_clip(tmp_path / "gap.mp4", frames)
    gap = clip_landmarks(path, use_cache=False)
    assert not gap.found[15:25].any() and gap.found[:15].all() and gap.found[26:].all()
    out, stats = _run_loop(path, gap, make_mode("expression", c=1.5))
    decoded = [f for f in __import__("tssw.video").video.open_video(path)]
    for i in range(15, 25):
        assert np.array_equal(out[i], decoded[i])
    assert stats["faces"] == gap.found.sum()


def test_render_writes_range_with_audio(tmp_path, seq):
    from tssw.video import open_video

    out = tmp_path / "new" / "folder" / "out.mp4"
    stats = render(SAMPLE, out, "beauty", {"strength": 1.0, "sex": "M"}, frame_range="10:40")
    assert stats["frames"] == 30 and stats["faces"] == 30
    with open_video(out) as r:
        assert r.info.frame_count == 30 and r.info.has_audio
        assert (r.info.width, r.info.height) == (360, 288)
    assert [p.name for p in out.parent.iterdir()] == ["out.mp4"]


def test_bad_input_fails_before_work(tmp_path, seq):
    with pytest.raises(OutputError, match="overwrite the input"):
        render(SAMPLE, SAMPLE, "expression", overwrite=True)
    with pytest.raises(ValueError, match="^c must be in"):
        render(SAMPLE, tmp_path / "o.mp4", "expression", {"c": 4})
    with pytest.raises(ValueError, match="range"):
        render(SAMPLE, tmp_path / "o.mp4", "expression", frame_range="50:500")
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot create the output folder"):
        render(SAMPLE, blocker / "o.mp4", "expression")
    with pytest.raises(VideoError, match="no such file"):
        render(tmp_path / "missing.mp4", tmp_path / "o.mp4", "expression")
    assert not (tmp_path / "o.mp4").exists()


def test_landmarks_of_another_video_are_refused(tmp_path, seq):
    from tssw.landmarks import io

    other = write_clip(tmp_path / "short.mp4", sample_frames(20))
    path = tmp_path / "short.json"
    io.save_json(clip_landmarks(other, use_cache=False), str(path))
    with pytest.raises(LandmarkError, match="do not match"):
        render(SAMPLE, tmp_path / "o.mp4", "expression", landmarks=path)
    assert not (tmp_path / "o.mp4").exists()


def test_cancel_leaves_nothing(tmp_path, seq):
    import threading

    cancel = threading.Event()

    def progress(done, total):
        if done == 5:
            cancel.set()

    with pytest.raises(Cancelled):
        render(SAMPLE, tmp_path / "c.mp4", "expression", progress=progress, cancel=cancel)
    assert list(tmp_path.iterdir()) == []


def test_cli_main_command(tmp_path, seq, capsys):
    from tssw.cli import main

    out = tmp_path / "out" / "sample_expression.mp4"
    assert main(["render", str(SAMPLE), "-o", str(out), "--mode", "expression", "--c", "1.3"]) == 0
    assert out.is_file()
    assert main(["render", str(SAMPLE), "-o", str(out), "--mode", "beauty", "--strength",
                 "2"]) == 1  # fmt: skip
    assert "strength must be in [0.0, 1.0]" in capsys.readouterr().err
    assert main(["render", str(SAMPLE), "-o", str(out), "--mode", "replacement"]) == 1
    assert "--source" in capsys.readouterr().err


def test_a_cache_entry_of_another_tracker_version_is_tracked_again(cache, seq):
    import json

    from tssw.landmarks import cache as lmcache
    from tssw.video import open_video

    with open_video(SAMPLE) as reader:
        info = reader.info
    key = lmcache.source_key(SAMPLE)
    entry = lmcache.entry_path(key, info.frame_count)
    lmcache.store(seq, key)
    assert lmcache.load(SAMPLE, info, key) is not None
    doc = json.loads(entry.read_text())
    doc["meta"]["track_version"] = lmcache.TRACK_VERSION - 1  # written by an older tracker
    entry.write_text(json.dumps(doc))
    assert lmcache.load(SAMPLE, info, key) is None
    assert not entry.exists()  # deleted, so the next render tracks with this tracker
