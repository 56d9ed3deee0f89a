"""Consistency of the command line: a track that does not exist is named, progress rates
are real from the first update and each stage reports its own time, out-of-range numbers
are refused in one line before any work."""

from __future__ import annotations

import os
import re
import subprocess

import numpy as np
import pytest

from tests._render_data import sample_frames, write_clip
from tests._safety import env, one_line, tssw_cmd
from tssw.cli import main


def test_a_track_that_does_not_exist_is_named_with_the_tracks_found(tmp_path, capsys):
    frames = [np.hstack([f, f[:, ::-1]]) for f in sample_frames(4)]  # two faces side by side
    clip = write_clip(tmp_path / "two.mp4", frames)
    out = tmp_path / "lm.json"
    assert main(["landmarks", str(clip), "-o", str(out), "--track", "9", "--quiet"]) == 1
    msg = one_line(capsys.readouterr().err)
    assert "track 9 does not exist" in msg and "tracks found: 0, 1" in msg
    assert not out.exists()
    assert main(["landmarks", str(clip), "-o", str(out), "--track", "1", "--quiet"]) == 0
    assert out.exists()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["render", "{clip}", "-o", "{out}", "--mode", "expression", "--alpha", "1e9"], "alpha must be in (0, 100]"),
        (["render", "{clip}", "-o", "{out}", "--mode", "expression", "--beta", "1e9"], "beta must be in (0, 1000]"),
        (["render", "{clip}", "-o", "{out}", "--mode", "expression", "--beta", "nan"], "beta must be in"),
        (["bench", "speed", "--frames", "-1", "--json", "{out}.json"], "--frames must be at least 1"),
    ],
)  # fmt: skip
def test_out_of_range_numbers_are_one_line(tmp_path, capsys, argv, needle):
    clip = write_clip(tmp_path / "c.mp4", sample_frames(2))
    out = tmp_path / "o.mp4"
    argv = [a.format(clip=clip, out=out) for a in argv]
    assert main(argv) == 1
    assert needle in one_line(capsys.readouterr().err)
    assert sorted(os.listdir(tmp_path)) == ["c.mp4"]


def test_progress_rates_are_real_and_stages_time_themselves(tmp_path):
    """``tssw render`` on a terminal (a pty): every rate it prints is one a 360x288 render
    can reach, and tracking's 'done in' line comes before rendering starts."""
    clip = write_clip(tmp_path / "c.mp4", sample_frames(40))
    master, slave = os.openpty()
    argv = tssw_cmd("render", clip, "-o", tmp_path / "o.mp4", "--mode", "expression")
    proc = subprocess.Popen(argv, stderr=slave, stdout=subprocess.DEVNULL,
                            env=env(TSSW_CACHE=tmp_path / "cache"))  # fmt: skip
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(timeout=120) == 0
    text = b"".join(chunks).decode(errors="replace")
    rates = [float(r) for r in re.findall(r"([\d.]+)/s", text)]
    # the first update used to print ~230000/s; a render over before the bar has a rate
    # shows "--.-/s" (a quiet machine renders these 40 frames in half a second)
    assert "/s" in text and all(r < 2000 for r in rates), text
    done = [m.start() for m in re.finditer(r"landmarks \d+ done in", text)]
    first_render = text.index("render [")
    assert done and done[0] < first_render, text
