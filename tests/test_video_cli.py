"""``tssw info``: text and JSON output, exit 1 with a message (no traceback) on bad input."""

import json

from tests.video_clips import SAMPLE
from tssw.cli import main


def test_info_text(capsys):
    assert main(["info", str(SAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "360x288" in out and "75 (container gives none)" in out and "mp2" in out


def test_info_json(capsys):
    assert main(["info", "--json", str(SAMPLE)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frame_count"] == 75 and d["fps"] == "25/1" and d["has_audio"] is True


def test_info_bad_inputs_exit_1_with_message(tmp_path, capsys):
    text = tmp_path / "notes.mp4"
    text.write_text("hello\n" * 20)
    for bad, words in [(tmp_path / "missing.mp4", "no such file"), (text, "not a video")]:
        assert main(["info", str(bad)]) == 1
        err = capsys.readouterr().err
        assert err.startswith("tssw info: error:") and words in err
        assert "Traceback" not in err
