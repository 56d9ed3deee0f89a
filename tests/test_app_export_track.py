"""The editor's export carries the track information `tssw render` uses (issue 8, "Editor:
preview = export"): per-point confidence and shot cuts from the editor's own analysis reach
the export, which reports the track (frames detected / bridged / faded / lost) as the CLI
prints it, with the same counts on the same clip.

The clip: the bundled speaker, six grey frames (he leaves), then the speaker again: two
shot cuts the tracker finds and a gap the track plan fades over.
"""

from __future__ import annotations

import numpy as np

from tests._landmark_data import sample_frames
from tests.app_fixtures import (  # noqa: E402, F401
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)


def _clip(path) -> str:
    from tssw.video import VideoWriter

    s = sample_frames()
    frames = list(s[:40]) + [np.full_like(s[0], 128)] * 6 + list(s[46:75])
    writer = VideoWriter(str(path), s[0].shape[1], s[0].shape[0], 25, crf=12)
    for f in frames:
        writer.write(f)
    writer.close()
    return str(path)


def test_export_uses_and_reports_the_track_as_tssw_render(
    qtbot,
    window,  # noqa: F811
    tmp_path,
    monkeypatch,
    capsys,
):
    from app.workers.engine import spec_sequence
    from app.workers.export import start_export
    from tssw.cli import main
    from tssw.pipeline import prepare_clip, track_line

    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))
    clip = _clip(tmp_path / "leaves.mp4")
    win = window
    drop_file(qtbot, win, clip)
    wait_open(qtbot, win)
    s, p = win.session, win.project
    qtbot.waitUntil(lambda: p.analysed.all() and s.analysis_worker is None, timeout=90_000)
    # The editor's analysis keeps what the tracker says besides the points.
    assert sorted(p.cuts) == [40, 46]
    assert np.isfinite(p.point_confidence[p.analysed]).all()
    spec = s.spec()
    assert spec.track.cuts == (40, 46)
    assert np.array_equal(spec.track.point_confidence, p.point_confidence)
    job = start_export(win, str(tmp_path / "edited.mp4"), (0, p.frame_count))
    with qtbot.waitSignal(job.finished, timeout=120_000) as blocker:
        pass
    ok, text = blocker.args
    assert ok, text
    report = job.result["track"]
    seq = spec_sequence(p.info, spec, identify=False)
    _, want = prepare_clip(seq, (p.info.height, p.info.width), float(p.info.fps), spec.method)
    assert report == want and report["cuts"] == 2
    assert report["lost"] >= 6 and report["detected"] == int(p.analysed.sum()) - report["lost"]
    assert track_line(report) in text  # shown at the end of the export
    assert win.messages[-1] == ("Export finished", text)
    # `tssw render` on the same clip tracks it itself and reports the same counts.
    capsys.readouterr()
    assert main(["render", clip, "-o", str(tmp_path / "cli.mp4"), "--mode", "expression"]) == 0
    printed = capsys.readouterr().out
    assert track_line(report) in printed, printed
