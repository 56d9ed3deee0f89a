"""``tssw landmarks`` end to end on the bundled sample, and its failure modes."""

import os
import shutil

import pytest

from tests._landmark_data import SAMPLE
from tssw.cli import main
from tssw.landmarks.io import load_json


def test_landmarks_command_writes_a_valid_file(tmp_path, capsys):
    out = tmp_path / "lm.json"
    assert main(["landmarks", SAMPLE, "-o", str(out), "--quiet"]) == 0
    from tssw.video import open_video

    with open_video(SAMPLE) as reader:
        seq = load_json(str(out), reader.info, SAMPLE)
    assert len(seq) == reader.info.frame_count == 75
    assert seq.found.all() and (seq.track_id == 0).all()
    assert seq.meta["detections"] <= 4
    assert (seq.forehead[:, :, 1] < seq.points[:, 17:27, 1].min(axis=1)[:, None]).all()
    assert "75 frames, face in 75" in capsys.readouterr().err


def test_csv_output_and_track_choice(tmp_path):
    out = tmp_path / "lm.csv"
    assert main(["landmarks", SAMPLE, "-o", str(out), "--quiet", "--every", "10"]) == 0
    assert out.read_text().startswith("frame,confidence,track,corrected,x0,y0")
    # There is one face: track 1 does not exist, and the command says so (nothing written).
    out2 = tmp_path / "t1.json"
    assert main(["landmarks", SAMPLE, "-o", str(out2), "--quiet", "--track", "1"]) == 1
    assert not out2.exists()


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda p: None, "no such file"),
        (lambda p: p.write_bytes(b""), ""),
        (lambda p: p.write_text("this is text, not a video"), ""),
    ],
)
def test_bad_inputs_exit_1_with_a_message(tmp_path, capsys, make, needle):
    video = tmp_path / "clip.mp4"
    make(video)
    out = tmp_path / "lm.json"
    assert main(["landmarks", str(video), "-o", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tssw landmarks: error: ") and needle in err
    assert "Traceback" not in err and not out.exists()


def test_bad_arguments_and_never_overwriting_the_input(tmp_path, capsys):
    assert main(["landmarks", SAMPLE, "-o", str(tmp_path / "x.json"), "--every", "0"]) == 1
    copy = tmp_path / "clip.mpg"
    shutil.copy(SAMPLE, copy)
    size = os.path.getsize(copy)
    assert main(["landmarks", str(copy), "-o", str(copy), "--quiet"]) == 1
    assert os.path.getsize(copy) == size
    assert "overwrite the input" in capsys.readouterr().err


def test_ctrl_c_leaves_no_output(tmp_path, monkeypatch, capsys):
    from tssw.cli import _progress

    def interrupt(self, done, total=None):
        if done >= 10:
            raise KeyboardInterrupt

    monkeypatch.setattr(_progress.ProgressBar, "update", interrupt)
    out = tmp_path / "lm.json"
    assert main(["landmarks", SAMPLE, "-o", str(out)]) == 130
    assert list(tmp_path.iterdir()) == []


def test_still_image(tmp_path):
    from tests._landmark_data import LFPW_IMAGE

    out = tmp_path / "still.json"
    assert main(["landmarks", LFPW_IMAGE, "-o", str(out), "--quiet"]) == 0
    seq = load_json(str(out))
    assert len(seq) == 1 and seq.found.all() and (seq.video.width, seq.video.height) == (300, 450)


def _encode(path, n, w, h):
    """A real clip made with a real codec (MPEG-4 part 2 in MP4): moving gray ramps."""
    import av
    import numpy as np

    with av.open(str(path), "w") as c:
        s = c.add_stream("mpeg4", rate=25)
        s.width, s.height, s.pix_fmt = w, h, "yuv420p"
        for i in range(n):
            img = np.full((h, w, 3), (i * 3) % 256, np.uint8)
            for p in s.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def test_landmarks_of_one_video_are_rejected_for_another(tmp_path):
    from tssw.errors import LandmarkError
    from tssw.video import open_video

    out = tmp_path / "lm.json"
    assert main(["landmarks", SAMPLE, "-o", str(out), "--quiet"]) == 0
    same_shape = tmp_path / "same_shape.mp4"
    _encode(same_shape, 75, 360, 288)
    other = tmp_path / "other.mp4"
    _encode(other, 20, 320, 240)
    with open_video(str(same_shape)) as r:
        with pytest.raises(LandmarkError, match="content differs"):
            load_json(str(out), r.info, str(same_shape))
    with open_video(str(other)) as r:
        with pytest.raises(LandmarkError) as err:
            load_json(str(out), r.info, str(other))
    msg = str(err.value)
    assert "other.mp4" in msg and "75" in msg and "20 frames" in msg and "320x240" in msg
