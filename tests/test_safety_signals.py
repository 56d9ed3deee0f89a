"""Signals through the real ``tssw`` process: SIGTERM mid-render exits 143 and leaves nothing,
kill -9 leaves a temporary that the next run in that folder removes, Ctrl-C while the
command starts up exits 130 without a traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from tests._render_data import SAMPLE, sample_frames, write_clip
from tests._safety import env, one_line, run_tssw, tssw_cmd


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """The sample forwards then backwards (150 frames: a render of some seconds) as H.264,
    and its landmarks (so a render starts writing at once)."""
    d = tmp_path_factory.mktemp("sig")
    frames = sample_frames()
    path = write_clip(d / "clip.mp4", frames + frames[::-1])
    from tssw.landmarks import io
    from tssw.pipeline import clip_landmarks

    io.save_json(clip_landmarks(path, use_cache=False), str(d / "lm.json"))
    return path, d / "lm.json"


def _start_render(clip, out):
    path, lm = clip
    argv = ["render", path, "-o", out, "--mode", "expression", "--landmarks", lm, "--crf", "30"]
    return subprocess.Popen(
        tssw_cmd(*argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env()
    )


def _wait_for_part(folder, proc, timeout=60.0):
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        parts = [n for n in os.listdir(folder) if n.endswith(".part")]
        if parts:
            time.sleep(0.2)  # some frames into the encode
            return parts
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the render never started writing")


def test_sigterm_mid_render_exits_143_and_leaves_nothing(clip, tmp_path):
    out = tmp_path / "out" / "edited.mp4"
    out.parent.mkdir()
    proc = _start_render(clip, out)
    _wait_for_part(out.parent, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in one_line(err)
    assert os.listdir(out.parent) == []


def test_kill_9_leftover_is_removed_by_the_next_run_in_that_folder(clip, tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    proc = _start_render(clip, folder / "a.mp4")
    parts = _wait_for_part(folder, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert [n for n in os.listdir(folder)] == parts  # kill -9 cannot clean up
    # A foreign file that merely looks similar is never touched.
    (folder / ".notes.part").write_text("mine")
    tiny = write_clip(tmp_path / "tiny.mp4", sample_frames(2))
    res = run_tssw("landmarks", tiny, "-o", folder / "b.json", "--quiet")
    assert res.returncode == 0, res.stderr
    assert sorted(os.listdir(folder)) == [".notes.part", "b.json"]


@pytest.mark.parametrize("after", [0.0, 0.1, 0.3])
def test_ctrl_c_while_starting_exits_130_without_traceback(after):
    # -X importtime reports each finished import on stderr: once ``tssw.bench`` (the
    # first package main() loads) is in, the commands' imports (numpy, OpenCV,
    # PyAV...: about a second) are under way. Before main() runs, the interpreter itself is
    # starting (site packages, ``import tssw.cli``: ~0.1 s), where no handler of ours exists.
    argv = tssw_cmd("info", SAMPLE)
    proc = subprocess.Popen(
        [argv[0], "-X", "importtime", *argv[1:]], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=env(),
    )  # fmt: skip
    for line in proc.stderr:
        if line.split("|")[-1].strip() == "tssw.bench":
            break
    else:
        raise AssertionError("tssw.bench was never imported")
    time.sleep(after)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=30)
    err = "\n".join(ln for ln in rest.splitlines() if not ln.startswith("import time:"))
    assert proc.returncode == 130, err
    assert "Traceback" not in err and one_line(err) == "cancelled"
