"""Reading real clips: metadata, true frame counts, exact random access, stills, sequences."""

from fractions import Fraction

import cv2
import numpy as np
import pytest

from tests.video_clips import SAMPLE, has_encoder, make_clip, pattern_frame
from tssw.video import open_video

FORMATS = {
    "mp4-h264": dict(name="a.mp4", codec="libx264", audio="aac"),
    "mov-hevc": dict(name="a.mov", codec="libx265", options={"x265-params": "log-level=error"}),
    "avi-mpeg4": dict(name="a.avi", codec="mpeg4", options={"bf": "2"}),
    "avi-mjpeg": dict(name="b.avi", codec="mjpeg", pix_fmt="yuvj420p"),
    "wmv-wmv2": dict(name="a.wmv", codec="wmv2", fmt="asf"),
    "mpg-mpeg1": dict(
        name="a.mpg", codec="mpeg1video", fmt="mpeg", audio="mp2", options={"bf": "2"}
    ),
}
INDICES = [0, 1, 5, 13, 12, 11, 40, 63, 17, 16, 62, 30, 29, 2]


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clips")
    out = {}
    for key, spec in FORMATS.items():
        spec = dict(spec)
        if not has_encoder(spec["codec"]):
            continue
        out[key] = make_clip(folder / spec.pop("name"), **spec)
    return out


@pytest.mark.parametrize("key", list(FORMATS))
def test_format_reads_and_random_access_matches_sequential(clips, key):
    if key not in clips:
        pytest.skip(f"this PyAV build has no {FORMATS[key]['codec']} encoder")
    with open_video(clips[key]) as r:
        info = r.info
        assert (info.width, info.height, info.frame_count) == (160, 128, 64)
        assert info.fps == Fraction(25)
        assert info.has_audio == ("audio" in FORMATS[key])
        seq = list(r)
        assert len(seq) == 64 and seq[0].shape == (128, 160, 3) and seq[0].dtype == np.uint8
        # The decoded pictures are the encoded ones (BGR order, not RGB), within codec loss.
        assert np.abs(seq[20].astype(int) - pattern_frame(20)).mean() < 12
        assert np.abs(seq[20].astype(int) - pattern_frame(21)).mean() > 15
        for i in INDICES:
            assert np.array_equal(r.frame(i), seq[i]), f"frame({i}) differs from sequential"
        assert r.stats["seeks"] >= 2  # random access really seeked, not only cached
        got = list(r.frames(37, 41))
        assert [i for i, _ in got] == [37, 38, 39, 40]
        assert all(np.array_equal(f, seq[i]) for i, f in got)
        ts = r.timestamps()
        assert np.allclose(ts, np.arange(64) / 25.0)


def test_bundled_sample_counts_frames_the_container_does_not_give():
    with open_video(SAMPLE) as r:
        info = r.info
        assert info.header_frame_count == 0  # MPEG program stream: no count in the header
        assert info.frame_count == 75 == sum(1 for _ in r)
        assert info.fps == Fraction(25) and info.duration == pytest.approx(3.0)
        assert info.has_audio and info.audio_codec == "mp2" and info.video_codec == "mpeg1video"
        assert (info.width, info.height) == (360, 288)
        seq = [f.copy() for f in r]
        for i in (74, 3, 40, 39, 12, 0):
            assert np.array_equal(r.frame(i), seq[i])


def test_frame_returns_a_copy_and_rejects_out_of_range(clips):
    with open_video(clips["mp4-h264"]) as r:
        a = r.frame(3)
        a[:] = 0
        assert r.frame(3).any()
        assert np.array_equal(r.frame(-1), r.frame(63))
        with pytest.raises(IndexError):
            r.frame(64)


def test_exact_ntsc_rate_and_rotation(tmp_path):
    path = make_clip(tmp_path / "ntsc.mp4", n=12, rate=Fraction(30000, 1001))
    with open_video(path) as r:
        assert r.info.fps == Fraction(30000, 1001)
        assert np.allclose(r.timestamps(), np.arange(12) * 1001 / 30000, atol=1e-9)
    # A display matrix of 90 degrees counterclockwise: frames come out upright, size swapped.
    import av

    rot = tmp_path / "rot.mp4"
    with av.open(str(rot), "w") as out:
        s = out.add_stream("libx264", rate=25)
        s.width, s.height, s.pix_fmt = 160, 128, "yuv420p"
        s.set_display_rotation(90)
        for i in range(4):
            f = av.VideoFrame.from_ndarray(pattern_frame(i), format="bgr24")
            f.pts = i
            for p in s.encode(f):
                out.mux(p)
        for p in s.encode(None):
            out.mux(p)
    with open_video(rot) as r:
        assert r.info.rotation == 270 and (r.info.width, r.info.height) == (128, 160)
        f = r.frame(2)
        assert f.shape == (160, 128, 3)
        assert np.abs(f.astype(int) - np.rot90(pattern_frame(2), 1)).mean() < 12


def test_still_image_is_a_one_frame_video(tmp_path):
    img = pattern_frame(7)
    path = tmp_path / "still.png"
    cv2.imwrite(str(path), img)
    with open_video(path) as r:
        assert r.info.is_still and r.info.frame_count == 1 and r.info.fps == 25
        assert (r.info.width, r.info.height) == (160, 128)
        assert np.array_equal(r.frame(0), img)
        assert len(list(r)) == 1


def test_image_sequence_folder_and_pattern(tmp_path):
    for i in range(1, 12):  # 1..11: natural order puts 10 and 11 last
        cv2.imwrite(str(tmp_path / f"img_{i:04d}.png"), pattern_frame(i))
    with open_video(tmp_path, fps=Fraction(30000, 1001)) as r:
        assert r.info.frame_count == 11 and r.info.is_still
        assert r.info.fps == Fraction(30000, 1001)
        assert np.array_equal(r.frame(9), pattern_frame(10))
    with open_video(tmp_path / "img_%04d.png") as r:
        frames = list(r.frames(8))
        assert [i for i, _ in frames] == [8, 9, 10]
        assert np.array_equal(frames[-1][1], pattern_frame(11))
