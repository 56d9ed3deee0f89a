"""Every output goes through tssw.outputs: never an input (or a frame of one), an existing
file only with --overwrite/-y, the right extension, the folder checked before any work, one
line for disk full and over-long names. Through the real command line, on generated media."""

from __future__ import annotations

import os

import cv2
import pytest

from tests._render_data import sample_frames, write_clip
from tests._safety import can_mount, one_line, run_in_tmpfs, snapshot
from tssw.cli import main
from tssw.video import open_video


@pytest.fixture(scope="module")
def media(tmp_path_factory):
    """A 12-frame H.264 clip of the sample's face and a 4-image PNG sequence of it."""
    d = tmp_path_factory.mktemp("media")
    frames = sample_frames(12)
    write_clip(d / "clip.mp4", frames)
    seq = d / "seq"
    seq.mkdir()
    for i, f in enumerate(frames[:4], 1):
        cv2.imwrite(str(seq / f"img_{i:04d}.png"), f)
    from tssw.landmarks import io
    from tssw.pipeline import clip_landmarks

    io.save_json(clip_landmarks(d / "clip.mp4", use_cache=False), str(d / "clip.json"))
    return d


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))


def _fails(capsys, argv) -> str:
    assert main(argv) == 1
    return one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    "source, target",
    [("seq/img_%04d.png", "seq/img_0003.png"), ("seq", "seq/img_0002.png")],
)
def test_landmarks_never_writes_over_a_frame_of_its_input_sequence(media, capsys, source, target):
    before = snapshot(media)
    msg = _fails(capsys, ["landmarks", str(media / source), "-o", str(media / target)])
    assert "would overwrite a frame of the input" in msg
    # refused even when the user asks to overwrite
    _fails(capsys, ["landmarks", str(media / source), "-o", str(media / target), "-y"])
    assert snapshot(media) == before


def test_landmarks_output_must_be_json_or_csv_and_new(media, tmp_path, capsys, cache):
    other = tmp_path / "other.mp4"
    other.write_bytes(b"an unrelated video")
    msg = _fails(capsys, ["landmarks", str(media / "clip.mp4"), "-o", str(other)])
    assert "must end in .json or .csv" in msg
    assert other.read_bytes() == b"an unrelated video"
    existing = tmp_path / "lm.json"
    existing.write_text("{}")
    msg = _fails(capsys, ["landmarks", str(media / "clip.mp4"), "-o", str(existing)])
    assert "exists; add --overwrite (-y)" in msg
    assert existing.read_text() == "{}"
    assert main(["landmarks", str(media / "clip.mp4"), "-o", str(existing), "-y", "--quiet"]) == 0
    assert '"format":"tssw-landmarks"' in existing.read_text()
    assert sorted(os.listdir(tmp_path)) == ["lm.json", "other.mp4"]


def test_render_replaces_an_existing_file_only_with_overwrite(media, tmp_path, capsys, cache):
    out = tmp_path / "existing.mp4"
    out.write_bytes(b"keep me")
    argv = ["render", str(media / "clip.mp4"), "-o", str(out), "--mode", "expression",
            "--landmarks", str(media / "clip.json")]  # fmt: skip
    msg = _fails(capsys, argv)
    assert msg.startswith("tssw render: error:") and "exists; add --overwrite" in msg
    assert out.read_bytes() == b"keep me"
    assert main([*argv, "--overwrite"]) == 0
    with open_video(out) as r:
        assert r.info.frame_count == 12
    assert os.listdir(tmp_path) == ["existing.mp4"]


def test_a_link_to_the_input_is_the_input(media, tmp_path, capsys):
    clip = media / "clip.mp4"
    before = clip.read_bytes()
    (tmp_path / "soft.mp4").symlink_to(clip)
    os.link(clip, tmp_path / "hard.mp4")
    for name in ("soft.mp4", "hard.mp4"):
        argv = ["render", str(clip), "-o", str(tmp_path / name), "-y", "--mode", "expression"]
        assert "would overwrite the input" in _fails(capsys, argv)
    assert clip.read_bytes() == before


def test_render_never_writes_over_a_makeup_template_or_a_replacement_source(
    media, tmp_path, capsys
):
    before = snapshot(media)
    clip = str(media / "clip.mp4")
    src = tmp_path / "source.mp4"
    src.write_bytes((media / "clip.mp4").read_bytes())
    argv = ["render", clip, "-o", str(src), "-y", "--mode", "replacement", "--source", str(src)]
    assert "would overwrite the input" in _fails(capsys, argv)
    assert src.read_bytes() == (media / "clip.mp4").read_bytes()
    assert snapshot(media) == before


@pytest.mark.parametrize(
    "output, needle",
    [
        ("", "output file name is empty"),
        ("{d}", "is a folder"),
        ("{d}/" + "x" * 300 + ".json", "file name too long"),
        ("{f}/sub/lm.json", "cannot create the output folder"),
    ],
)
def test_landmarks_checks_its_output_before_tracking(media, tmp_path, capsys, output, needle):
    (tmp_path / "afile").write_text("x")
    target = output.format(d=tmp_path, f=tmp_path / "afile")
    msg = _fails(capsys, ["landmarks", str(media / "clip.mp4"), "-o", target])
    assert needle in msg and ".part" not in msg and ".tssw-" not in msg
    assert sorted(os.listdir(tmp_path)) == ["afile"]


def test_render_checks_an_over_long_name(media, tmp_path, capsys):
    msg = _fails(
        capsys, ["render", str(media / "clip.mp4"), "-o", str(tmp_path / ("v" * 300 + ".mp4")),
                 "--mode", "expression"],
    )  # fmt: skip
    assert "file name too long" in msg
    assert os.listdir(tmp_path) == []


needs_mount = pytest.mark.skipif(not can_mount(), reason="needs unshare -r -m (user namespaces)")


@needs_mount
def test_read_only_folder_is_refused_up_front(media, tmp_path):
    mp = tmp_path / "ro"
    mp.mkdir()
    res = run_in_tmpfs(mp, "ro", "landmarks", media / "clip.mp4", "-o", mp / "lm.json")
    assert res.returncode == 1, res.stderr
    assert "not writable" in one_line(res.stderr) and "done in" not in res.stderr
    assert res.stdout.split("LISTING:")[1].split() == []


@needs_mount
@pytest.mark.parametrize("command", ["render", "landmarks"])
def test_disk_full_is_one_line_and_leaves_nothing(media, tmp_path, command):
    mp = tmp_path / "full"
    mp.mkdir()
    out = mp / ("out.mp4" if command == "render" else "lm.json")
    extra = (
        ["--mode", "expression", "--landmarks", media / "clip.json"]
        if command == "render"
        else ["--quiet"]
    )
    res = run_in_tmpfs(
        mp, "size=8k", command, media / "clip.mp4", "-o", out, *extra,
        TSSW_CACHE=tmp_path / "cache",
    )  # fmt: skip
    assert res.returncode == 1, res.stderr
    assert "no space left" in one_line(res.stderr)
    assert res.stdout.split("LISTING:")[1].split() == []  # no output, no temporary
