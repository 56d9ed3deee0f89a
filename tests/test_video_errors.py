"""Each bad input gives a VideoError with a message that names the problem."""

import pathlib

import numpy as np
import pytest

from tests.video_clips import make_audio_only, make_clip
from tssw.errors import VideoError
from tssw.video import open_video


def test_missing_file(tmp_path):
    with pytest.raises(VideoError, match="no such file"):
        open_video(tmp_path / "nope.mp4")


def test_zero_byte_file(tmp_path):
    p = tmp_path / "empty.mp4"
    p.touch()
    with pytest.raises(VideoError, match="empty"):
        open_video(p)


def test_text_file_named_mp4(tmp_path):
    p = tmp_path / "notes.mp4"
    p.write_text("this is not a video\n" * 50)
    with pytest.raises(VideoError, match="not a video"):
        open_video(p)


def test_audio_only_file(tmp_path):
    p = make_audio_only(tmp_path / "tone.m4a")
    with pytest.raises(VideoError, match="audio only"):
        open_video(p)


def test_empty_folder(tmp_path):
    with pytest.raises(VideoError, match="no images"):
        open_video(tmp_path)


def test_damaged_image(tmp_path):
    p = tmp_path / "broken.png"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
    with pytest.raises(VideoError, match="not an image"):
        open_video(p)


def test_truncated_mp4_without_index_is_rejected(tmp_path):
    # Default MP4s keep their index (moov) at the end: cutting the tail loses all of it.
    p = make_clip(tmp_path / "full.mp4")
    data = p.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(VideoError, match="damaged|truncated"):
        open_video(cut)


def test_truncated_faststart_mp4_gives_the_frames_that_remain(tmp_path):
    # Index first, so the header still claims 64 frames while only part of the data remains.
    p = make_clip(tmp_path / "fs.mp4", container_options={"movflags": "faststart"})
    data = p.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) * 6 // 10])
    with open_video(cut) as r:
        assert r.info.header_frame_count == 64
        assert 0 < r.info.frame_count < 64
        frames = list(r)
        assert len(frames) == r.info.frame_count
        last = r.info.frame_count - 1
        assert np.array_equal(r.frame(last), frames[last])


def test_truncated_mp4_with_no_decodable_frame(tmp_path):
    p = make_clip(tmp_path / "fs.mp4", container_options={"movflags": "faststart"})
    data = p.read_bytes()
    mdat = data.index(b"mdat")
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: mdat + 40])  # the index and a few bytes of the first frame
    with pytest.raises(VideoError, match="no video frame could be decoded"):
        open_video(cut)


def test_header_frame_count_wrong_mpeg1_has_none(tmp_path):
    p = make_clip(tmp_path / "a.mpg", codec="mpeg1video", fmt="mpeg", n=40)
    with open_video(p) as r:
        assert r.info.header_frame_count != 40
        assert r.info.frame_count == 40 == len(list(r))


def test_frame_count_cache_follows_file_changes(tmp_path):
    p = make_clip(tmp_path / "a.mp4", n=20)
    with open_video(p) as r:
        assert r.info.frame_count == 20
    make_clip(tmp_path / "b.mp4", n=30)
    pathlib.Path(tmp_path / "b.mp4").replace(p)  # same path, new size and mtime
    with open_video(p) as r:
        assert r.info.frame_count == 30
