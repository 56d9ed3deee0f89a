"""Writing H.264/MP4: exact rates, VFR timestamps, audio carried and cut, nothing left behind."""

import os
import threading
from fractions import Fraction

import av
import numpy as np
import pytest

from tests.video_clips import SAMPLE, make_clip, pattern_frame, stream_seconds
from tssw.errors import Cancelled, OutputError
from tssw.video import VideoWriter, open_video, transcode


def _leftovers(folder):
    return [n for n in os.listdir(folder) if n.endswith(".part")]


def test_writer_keeps_30000_1001_exactly(tmp_path):
    out = tmp_path / "ntsc.mp4"
    rate = Fraction(30000, 1001)
    with VideoWriter(out, 160, 128, rate, preset="ultrafast") as w:
        for i in range(30):
            w.write(pattern_frame(i))
    assert w.encoder in ("libx264", "libopenh264") or w.encoder.startswith("h264")
    with open_video(out) as r:
        assert r.info.fps == rate and r.info.frame_count == 30
        assert not r.info.variable_frame_rate
        assert np.allclose(r.timestamps(), np.arange(30) * 1001 / 30000, atol=1e-9)
        assert np.abs(r.frame(12).astype(int) - pattern_frame(12)).mean() < 4
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.codec_context.name == "h264" and s.codec_context.pix_fmt == "yuv420p"


def test_writer_keeps_variable_timestamps(tmp_path):
    ts = np.cumsum([0, 0.04, 0.04, 0.1, 0.02, 0.04, 0.2, 0.04, 0.04, 0.04]) + 5.0
    out = tmp_path / "vfr.mp4"
    with VideoWriter(out, 160, 128, Fraction(25), timestamps=ts, preset="ultrafast") as w:
        for i in range(len(ts)):
            w.write(pattern_frame(i))
    with open_video(out) as r:
        assert r.info.variable_frame_rate and r.info.frame_count == len(ts)
        assert np.allclose(r.timestamps(), ts - ts[0], atol=2e-5)


def test_odd_size_is_padded_to_even(tmp_path):
    out = tmp_path / "odd.mp4"
    with VideoWriter(out, 161, 127, 25, preset="ultrafast") as w:
        assert w.output_size == (162, 128)
        for i in range(3):
            w.write(pattern_frame(i, 161, 127))
    with open_video(out) as r:
        assert (r.info.width, r.info.height) == (162, 128)


def test_wrong_frame_shape_is_refused(tmp_path):
    with VideoWriter(tmp_path / "x.mp4", 160, 128, 25) as w:
        with pytest.raises(ValueError, match="frame must be"):
            w.write(np.zeros((10, 10, 3), np.uint8))
        w.write(pattern_frame(0))


def test_transcode_copies_aac_and_cuts_it_to_the_range(tmp_path):
    src = make_clip(tmp_path / "src.mp4", audio="aac", n=64)
    out = tmp_path / "cut.mp4"
    res = transcode(src, out, start=10, stop=40, preset="ultrafast")
    assert res == {"frames": 30, "audio": "copy", "encoder": res["encoder"]}
    with open_video(out) as r:
        assert r.info.frame_count == 30 and r.info.fps == 25 and r.info.has_audio
        # Frame 0 of the output is frame 10 of the source.
        assert np.abs(r.frame(0).astype(int) - pattern_frame(10)).mean() < 6
    # 30 frames at 25 fps = 1.2 s; copying cuts at 1024-sample packets (23 ms).
    assert stream_seconds(out, "audio") == pytest.approx(1.2, abs=0.035)


def test_sample_mp2_audio_becomes_aac_cut_to_the_frames(tmp_path):
    out = tmp_path / "sample_cut.mp4"
    res = transcode(SAMPLE, out, start=25, stop=50, preset="ultrafast")
    assert res["audio"] == "aac" and res["frames"] == 25
    with av.open(str(out)) as c:
        assert c.streams.audio[0].codec_context.name == "aac"
    assert stream_seconds(out, "audio") == pytest.approx(1.0, abs=0.03)
    with open_video(out) as r, open_video(SAMPLE) as s:
        assert np.abs(r.frame(0).astype(int) - s.frame(25)).mean() < 4


def test_cancelled_export_leaves_no_file(tmp_path):
    out = tmp_path / "cancelled.mp4"
    cancel = threading.Event()
    seen = []

    def progress(done, total):
        seen.append((done, total))
        if done == 10:
            cancel.set()

    with pytest.raises(Cancelled):
        transcode(SAMPLE, out, progress=progress, cancel=cancel, preset="ultrafast")
    assert seen[0] == (1, 75) and len(seen) == 10
    assert not out.exists() and _leftovers(tmp_path) == []


def test_exception_inside_writer_and_abort_leave_no_file(tmp_path):
    out = tmp_path / "failed.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(out, 160, 128, 25, audio_source=SAMPLE, threaded=False) as w:
            for i in range(60):  # past x264's lookahead, so packets reach the file
                w.write(pattern_frame(i))
            assert os.path.getsize(w.temp_path) > 0 and not out.exists()
            raise RuntimeError("render failed")
    assert not out.exists() and _leftovers(tmp_path) == []
    w = VideoWriter(out, 160, 128, 25, threaded=False)
    w.write(pattern_frame(0))
    w.abort()
    assert not out.exists() and _leftovers(tmp_path) == []


def test_refuses_to_overwrite_the_input_and_bad_folders(tmp_path):
    src = make_clip(tmp_path / "in.mp4", n=5)
    before = src.read_bytes()
    with pytest.raises(OutputError, match="overwrite the input"):
        VideoWriter(src, 160, 128, 25, audio_source=src)
    with pytest.raises(OutputError, match="overwrite the input"):
        transcode(src, src, overwrite=True)
    assert src.read_bytes() == before
    with pytest.raises(OutputError, match="cannot create the output folder"):
        VideoWriter(src / "out.mp4", 160, 128, 25)  # "folder" is a file
    with pytest.raises(ValueError, match="preset"):
        VideoWriter(tmp_path / "o.mp4", 160, 128, 25, preset="warp9")
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("threaded", [False, True])
def test_transcode_full_clip_threaded_or_not(tmp_path, threaded):
    src = make_clip(tmp_path / "src.avi", codec="mpeg4", n=40)
    out = tmp_path / "out.mp4"
    transcode(src, out, preset="ultrafast", threaded=threaded, decode_thread=threaded)
    with open_video(out) as r, open_video(src) as s:
        assert r.info.frame_count == 40 and not r.info.has_audio
        assert np.abs(r.frame(39).astype(int) - s.frame(39)).mean() < 4


def test_writer_puts_a_keyframe_at_least_every_keyframe_seconds(tmp_path):
    import av
    import numpy as np

    from tssw.video import VideoWriter

    out = tmp_path / "gop.mp4"
    rng = np.random.default_rng(0)
    with VideoWriter(out, 64, 48, 25, keyframe_seconds=1.0, preset="ultrafast") as w:
        for _ in range(100):
            w.write(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
    with av.open(str(out)) as c:
        keys = [i for i, p in enumerate(c.demux(c.streams.video[0])) if p.is_keyframe]
    assert keys[0] == 0 and len(keys) >= 4
    assert max(b - a for a, b in zip(keys, keys[1:], strict=False)) <= 25
