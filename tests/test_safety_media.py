"""Media that used to go wrong, through the real command line on generated files: variable
frame rate keeps its times, the landmark cache never mixes two clips, WMA and MP3 audio,
``%`` in names, image sequences and faceless clips in every mode."""

from __future__ import annotations

import json
import os
from fractions import Fraction

import av
import cv2
import numpy as np
import pytest

from tests._render_data import sample_frames, write_clip
from tests._safety import one_line, snapshot
from tests.video_clips import pattern_frame, write_tone
from tssw.cli import main
from tssw.video import open_video


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _render(capsys, src, out, *extra, mode="expression"):
    code = main(["render", str(src), "-o", str(out), "--mode", mode, *map(str, extra)])
    return code, capsys.readouterr().err


# -- item 3: variable frame rate ------------------------------------------------------------
def _vfr_clip(path, frames, gaps_ms):
    """H.264 MP4 in a 1/1000 time base with the given frame intervals, and a tone."""
    with av.open(str(path), "w") as out:
        v = out.add_stream("libx264", rate=30)
        h, w = frames[0].shape[:2]
        v.width, v.height, v.pix_fmt = w, h, "yuv420p"
        v.codec_context.time_base = Fraction(1, 1000)
        a = out.add_stream("aac", rate=44100)
        a.layout = "stereo"
        t = 0
        for f, gap in zip(frames, gaps_ms, strict=True):
            frame = av.VideoFrame.from_ndarray(f, format="bgr24")
            frame.pts, frame.time_base = t, Fraction(1, 1000)
            for p in v.encode(frame):
                out.mux(p)
            t += gap
        for p in v.encode(None):
            out.mux(p)
        write_tone(out, a, seconds=t / 1000)
    return path


def test_variable_frame_rate_render_keeps_every_frame_time(tmp_path, capsys):
    frames = sample_frames(24)
    gaps = [33, 33, 33, 67, 67, 20, 20, 20, 100, 33] * 2 + [33, 50, 50, 33]
    src = _vfr_clip(tmp_path / "phone.mp4", frames, gaps)
    with open_video(src) as r:
        assert r.info.variable_frame_rate
        ts_in = r.timestamps()
    out = tmp_path / "out.mp4"
    code, err = _render(capsys, src, out, "--range", "2:22")
    assert code == 0, err
    with open_video(out) as r:
        ts_out = r.timestamps()
        assert r.info.has_audio
    assert len(ts_out) == 20
    # frame i of the output is shown when input frame 2 + i was (to the millisecond)
    np.testing.assert_allclose(ts_out, ts_in[2:22] - ts_in[2], atol=1.5e-3)


# -- item 4: the landmark cache ---------------------------------------------------------------
def _raw_avi(path, frames):
    """Uncompressed AVI: equal sizes and headers, so two clips share their first MiB."""
    with av.open(str(path), "w", format="avi") as out:
        s = out.add_stream("rawvideo", rate=25)
        s.height, s.width = frames[0].shape[:2]
        s.pix_fmt = "bgr24"
        for f in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(f), "bgr24")):
                out.mux(p)
        for p in s.encode(None):
            out.mux(p)
    return path


def test_cache_tells_apart_clips_with_the_same_first_mib(tmp_path, capsys, cache):
    a = [f[40:240, 80:280] for f in sample_frames(16)]
    b = [f if i < 10 else np.roll(f, 64, axis=1) for i, f in enumerate(a)]  # face moves 64 px
    clip_a, clip_b = _raw_avi(tmp_path / "a.avi", a), _raw_avi(tmp_path / "b.avi", b)
    head = 1 << 20
    assert clip_a.stat().st_size == clip_b.stat().st_size
    assert clip_a.read_bytes()[:head] == clip_b.read_bytes()[:head]
    for clip in (clip_a, clip_b):
        code, err = _render(capsys, clip, tmp_path / f"{clip.stem}.mp4")
        assert code == 0, err
    entries = sorted(cache.glob("*.json"))
    assert len(entries) == 2
    xs = [np.nanmean([p[0] for p in json.loads(e.read_text())["frames"][12]["points"]])
          for e in entries]  # fmt: skip
    assert abs(abs(xs[0] - xs[1]) - 64) < 4  # each clip got its own landmarks
    assert main(["cache"]) == 0
    assert f"{cache}: 2 cached landmark files" in capsys.readouterr().out
    # --landmarks files are checked by the same whole-file hash: a's are refused for b
    (entry_a,) = [e for e in entries if json.loads(e.read_text())["video"]["name"] == "a.avi"]
    code, err = _render(capsys, clip_b, tmp_path / "x.mp4", "--landmarks", entry_a)
    assert code == 1 and "content differs" in one_line(err)


DAMAGES = [
    lambda e: e.write_text(e.read_text()[:100]),  # truncated
    lambda e: e.write_text('{"format": "tssw-landmarks", "version": 1, "frames": "x"}'),
    lambda e: e.write_bytes(b"\xff\xfe\x00garbage"),
    lambda e: e.write_text(json.dumps({**json.loads(e.read_text()), "meta": []})),
]


def test_a_damaged_cache_entry_is_recomputed(tmp_path, capsys, cache):
    clip = write_clip(tmp_path / "c.mp4", sample_frames(4))
    code, err = _render(capsys, clip, tmp_path / "1.mp4")
    assert code == 0, err
    (entry,) = cache.glob("*.json")
    for i, damage in enumerate(DAMAGES):  # each used to crash every render of the clip
        damage(entry)
        code, err = _render(capsys, clip, tmp_path / f"{i}.mp4", "-y")
        assert code == 0, err
        assert json.loads(entry.read_text())["format"] == "tssw-landmarks"
    assert main(["cache", "clear"]) == 0
    assert "removed 1 cached landmark files" in capsys.readouterr().out
    assert list(cache.iterdir()) == []


# -- item 5: audio layouts and MP3 ------------------------------------------------------------
def _clip_with_audio(path, vcodec, acodec, layout, fmt=None, n=10):
    with av.open(str(path), "w", format=fmt) as out:
        v = out.add_stream(vcodec, rate=25)
        v.width, v.height, v.pix_fmt = 160, 128, "yuv420p"
        a = out.add_stream(acodec, rate=44100)
        a.layout, a.bit_rate = layout, 96000
        for i in range(n):
            frame = av.VideoFrame.from_ndarray(pattern_frame(i), format="bgr24")
            frame.pts, frame.time_base = i, Fraction(1, 25)
            for p in v.encode(frame):
                out.mux(p)
        for p in v.encode(None):
            out.mux(p)
        write_tone(out, a, seconds=n / 25)
    return path


@pytest.mark.parametrize(
    "name, vcodec, acodec, layout, fmt, channels",
    [
        ("wma.wmv", "wmv2", "wmav2", "mono", None, 1),
        ("mp3.avi", "mpeg4", "libmp3lame", "stereo", None, 2),
    ],
)
def test_wma_and_mp3_audio_render(tmp_path, capsys, name, vcodec, acodec, layout, fmt, channels):
    src = _clip_with_audio(tmp_path / name, vcodec, acodec, layout, fmt)
    out = tmp_path / "out.mp4"
    code, err = _render(capsys, src, out, mode="makeup")  # no face: copied through
    assert code == 0, err
    with av.open(str(out)) as c:
        a = c.streams.audio[0]
        assert a.codec_context.channels == channels
        # MP3 is carried as it is (no re-encode); WMA becomes AAC
        assert a.codec_context.name in (("mp3float", "mp3") if acodec == "libmp3lame" else ("aac",))


# -- item 6: '%' in names -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["my%20dog.mp4", "100%done.mp4", "take%d.mp4"])
def test_percent_in_a_file_name_is_a_file_not_a_pattern(tmp_path, capsys, name):
    src = write_clip(tmp_path / "plain.mp4", [pattern_frame(i) for i in range(6)])
    src = src.rename(tmp_path / name)
    assert main(["info", str(src)]) == 0
    assert "6" in capsys.readouterr().out
    out = tmp_path / ("out_" + name)
    code, err = _render(capsys, src, out)
    assert code == 0, err
    with open_video(out) as r:
        assert r.info.frame_count == 6


# -- item 13: image sequences and faceless clips --------------------------------------------
@pytest.mark.parametrize("form", ["pattern", "folder"])
def test_render_reads_image_sequences(tmp_path, capsys, form):
    seq = tmp_path / "seq"
    seq.mkdir()
    for i, f in enumerate(sample_frames(5), 1):
        cv2.imwrite(str(seq / f"img_{i:04d}.png"), f)
    before = snapshot(seq)
    src = seq / "img_%04d.png" if form == "pattern" else seq
    code, err = _render(capsys, src, tmp_path / "out.mp4")
    assert code == 0, err
    with open_video(tmp_path / "out.mp4") as r:
        assert r.info.frame_count == 5
    assert snapshot(seq) == before


@pytest.mark.parametrize("mode", ["expression", "beauty", "makeup"])
def test_a_faceless_clip_is_copied_through_with_a_warning(tmp_path, capsys, mode):
    src = write_clip(tmp_path / "wall.mp4", [pattern_frame(i) for i in range(8)])
    out = tmp_path / "out.mp4"
    code, err = _render(capsys, src, out, mode=mode)
    assert code == 0, err
    assert "warning: no face found in frames 0:8; the clip is copied unchanged" in err
    with open_video(src) as a, open_video(out) as b:
        assert b.info.frame_count == 8
        diff = [np.abs(x.astype(int) - y).mean() for x, y in zip(a, b, strict=True)]
    assert max(diff) < 3  # re-encoded, not edited


def test_a_missing_input_is_one_line(tmp_path, capsys):
    code, err = _render(capsys, tmp_path / "nothing.mp4", tmp_path / "o.mp4")
    assert code == 1 and "no such file" in one_line(err)
    assert os.listdir(tmp_path) == []
