"""Landmark files: JSON round trip and validation, CSV, 300-W .pts."""

import json
import os
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest

from tests._landmark_data import LFPW_PTS, SAMPLE
from tssw.errors import LandmarkError
from tssw.landmarks.io import load_csv, load_json, read_pts, save_csv, save_json, write_pts
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity, file_hash


def make_sequence(t=6, path=SAMPLE, width=360, height=288):
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 300, size=(t, 68, 2)).round(3)
    pts[2] = np.nan
    fh = rng.uniform(0, 300, size=(t, 7, 2)).round(3)
    fh[2] = np.nan
    info = SimpleNamespace(path=path, width=width, height=height, fps=Fraction(25), frame_count=t)
    conf = np.linspace(0, 1, t).round(4)
    conf[2] = 0.0
    track = np.array([0, 0, -1, 0, 1, 1][:t])
    corrected = np.zeros(t, bool)
    corrected[4] = True
    video = VideoIdentity.from_info(info)
    return LandmarkSequence(video, pts, conf, track, fh, corrected, meta={"every": 30}), info


def test_json_round_trip(tmp_path):
    seq, info = make_sequence()
    path = str(tmp_path / "lm.json")
    save_json(seq, path)
    with open(path) as fh:
        doc = json.load(fh)
    assert doc["format"] == "tssw-landmarks" and doc["version"] == 1
    assert doc["frames"][2]["points"] is None
    back = load_json(path, info)
    np.testing.assert_array_equal(back.points, seq.points)
    np.testing.assert_array_equal(back.forehead, seq.forehead)
    np.testing.assert_array_equal(back.confidence, seq.confidence)
    np.testing.assert_array_equal(back.track_id, seq.track_id)
    np.testing.assert_array_equal(back.corrected, seq.corrected)
    assert back.video == seq.video and back.video.content_hash == file_hash(SAMPLE)
    assert back.meta == {"every": 30}
    assert [p.name for p in tmp_path.iterdir()] == ["lm.json"]  # no temporary left over


def test_validation_rejects_another_video_and_says_why(tmp_path):
    seq, info = make_sequence()
    path = str(tmp_path / "lm.json")
    save_json(seq, path)
    other = SimpleNamespace(path=None, width=640, height=480, fps=Fraction(30), frame_count=90)
    with pytest.raises(LandmarkError) as err:
        load_json(path, other)
    msg = str(err.value)
    assert "6 frames" in msg and "90 frames" in msg and "360x288" in msg and "640x480" in msg
    # Same size and length, different file content.
    fake = tmp_path / "other.mpg"
    fake.write_bytes(b"\0" * 1000)
    same_shape = SimpleNamespace(path=str(fake), width=360, height=288, fps=25, frame_count=6)
    with pytest.raises(LandmarkError, match="content differs"):
        seq.validate_for(same_shape)
    seq.validate_for(info)  # and the right video passes


@pytest.mark.parametrize(
    "content, needle",
    [
        ("not json", "not a landmarks JSON"),
        ('{"format": "something-else"}', "not a tssw landmarks file"),
        ('{"format": "tssw-landmarks", "version": 99}', "version 99"),
        ('{"format": "tssw-landmarks", "version": 1, "frames": [{}]}', "malformed"),
    ],
)
def test_bad_json_files_have_clear_messages(tmp_path, content, needle):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(LandmarkError, match=needle):
        load_json(str(path))
    with pytest.raises(LandmarkError, match="not found"):
        load_json(str(tmp_path / "missing.json"))


def test_csv_round_trip(tmp_path):
    seq, _ = make_sequence()
    path = str(tmp_path / "lm.csv")
    save_csv(seq, path)
    back = load_csv(path, seq.video)
    np.testing.assert_allclose(back.points, seq.points, atol=5e-4)
    np.testing.assert_allclose(back.forehead, seq.forehead, atol=5e-4)
    np.testing.assert_array_equal(back.track_id, seq.track_id)
    np.testing.assert_array_equal(back.corrected, seq.corrected)
    short = VideoIdentity("x", 360, 288, 7, Fraction(25))
    with pytest.raises(LandmarkError, match="6 frames"):
        load_csv(path, short)


def test_pts_round_trip_and_one_based_convention(tmp_path):
    pts = read_pts(LFPW_PTS)
    assert pts.shape == (68, 2)
    with open(LFPW_PTS) as fh:
        first = [float(v) for v in fh.read().split("{")[1].split()[:2]]
    np.testing.assert_allclose(pts[0], np.array(first) - 1.0)  # file is 1-based
    out = str(tmp_path / "copy.pts")
    write_pts(out, pts)
    np.testing.assert_allclose(read_pts(out), pts, atol=1e-6)
    with pytest.raises(ValueError):
        write_pts(out, np.full((68, 2), np.nan))
    bad = tmp_path / "bad.pts"
    bad.write_text("version: 1\nn_points: 68\n{\n1 2\n}\n")
    with pytest.raises(LandmarkError, match="68 points, found 1"):
        read_pts(str(bad))
    assert os.path.exists(out)


def test_sequence_checks_shapes():
    v = VideoIdentity("x", 10, 10, 2, Fraction(25))
    with pytest.raises(LandmarkError):
        LandmarkSequence(v, np.zeros((2, 66, 2)))
    with pytest.raises(LandmarkError):
        LandmarkSequence(v, np.zeros((2, 68, 2)), confidence=np.zeros(3))


def test_pts_folder_round_trip(tmp_path):
    from tssw.landmarks.io import load_pts_folder, save_pts_folder

    seq, _ = make_sequence()
    assert save_pts_folder(seq, str(tmp_path / "pts")) == 5  # frame 2 has no face
    assert sorted(os.listdir(tmp_path / "pts"))[:2] == ["000001.pts", "000002.pts"]
    back = load_pts_folder(str(tmp_path / "pts"), seq.video)
    np.testing.assert_allclose(back.points, seq.points, atol=1e-5)
    assert not back.found[2]
    (tmp_path / "pts" / "000099.pts").write_text((tmp_path / "pts" / "000001.pts").read_text())
    with pytest.raises(LandmarkError, match="frame 98"):
        load_pts_folder(str(tmp_path / "pts"), seq.video)
