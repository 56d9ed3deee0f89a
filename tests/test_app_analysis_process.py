"""The landmark analysis runs in a child process (issue 10: on a worker thread it held the
GIL the GUI thread and the provisional previews need): the same messages as in the
editor's process, a cancel stops it at its next frame and the next analysis runs, an
error reaches the editor as one line and the child serves on."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.video_clips import SAMPLE


def _points(items) -> np.ndarray:
    chunks = [item for item in items if item[0] == "points"]
    return np.concatenate([c[2] for c in chunks])


def _fresh_cache(monkeypatch, folder) -> None:
    """An empty cache for the next analysis (a finished one is kept and replayed)."""
    monkeypatch.setenv("TSSW_CACHE", str(folder))


def test_analysis_process_matches_cancels_and_reports_errors(tmp_path, monkeypatch):
    from app.workers import analysis, analysis_process
    from tssw.errors import TsswError

    _fresh_cache(monkeypatch, tmp_path / "c1")
    items = list(analysis_process.AnalysisJob(str(SAMPLE)).messages())
    _fresh_cache(monkeypatch, tmp_path / "c2")
    want = list(analysis.landmark_analysis(str(SAMPLE)))
    assert [i[0] for i in items] == [i[0] for i in want]
    assert np.array_equal(_points(items), _points(want), equal_nan=True)
    assert [i[1] for i in items if i[0] == "thumb"] == [i[1] for i in want if i[0] == "thumb"]

    _fresh_cache(monkeypatch, tmp_path / "c3")
    job = analysis_process.AnalysisJob(str(SAMPLE))
    messages = job.messages()
    assert next(messages)[0] in ("thumb", "points")
    t0 = time.perf_counter()
    job.cancel()
    rest = list(messages)
    assert time.perf_counter() - t0 < 1.0 and len(rest) < len(items) // 2
    # the next analysis runs in full after the cancelled one
    again = list(analysis_process.AnalysisJob(str(SAMPLE)).messages())
    assert np.array_equal(_points(again), _points(want), equal_nan=True)

    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video at all")
    with pytest.raises(TsswError) as err:
        list(analysis_process.AnalysisJob(str(bad)).messages())
    assert "\n" not in str(err.value)
    assert analysis_process._get().alive()


def test_a_dead_analysis_process_is_an_error_and_the_next_one_starts(tmp_path, monkeypatch):
    from app.workers import analysis_process
    from tssw.errors import TsswError

    _fresh_cache(monkeypatch, tmp_path / "cache")

    job = analysis_process.AnalysisJob(str(SAMPLE))
    messages = job.messages()
    next(messages)
    analysis_process._get().proc.kill()
    with pytest.raises(TsswError, match="analysis process stopped"):
        list(messages)
    items = list(analysis_process.AnalysisJob(str(SAMPLE)).messages())
    assert sum(i[0] == "points" for i in items) > 0
