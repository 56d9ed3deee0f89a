"""The editor keeps a finished landmark analysis per clip: a clip opened again replays it
instead of tracking again (``app.workers.analysis_cache``); a damaged entry is analysed
again, a cancelled analysis leaves none."""

from __future__ import annotations

import shutil

import numpy as np

from tests.app_fixtures import as_user, no_dangling_threads  # noqa: F401
from tests.video_clips import SAMPLE


def _frames(items, n):
    """Per frame: points, confidence, point confidences, faces; and the cuts and thumbs."""
    pts, conf, pconf = np.full((n, 68, 2), np.nan), np.full(n, np.nan), np.full((n, 68), np.nan)
    faces, cuts, thumbs = [None] * n, [], {}
    for item in items:
        if item[0] == "points":
            _, s, p, c, f, pc, cu = item
            pts[s : s + len(p)], conf[s : s + len(p)], pconf[s : s + len(p)] = p, c, pc
            faces[s : s + len(p)] = f
            cuts += list(cu)
        elif item[0] == "thumb":
            thumbs[item[1]] = item[2]
    return pts, conf, pconf, faces, cuts, thumbs


def _same(a, b, n) -> None:
    A, B = _frames(a, n), _frames(b, n)
    for x, y in zip(A[:3], B[:3], strict=True):
        assert np.array_equal(x, y, equal_nan=True)
    assert all(fa.keys() == fb.keys() for fa, fb in zip(A[3], B[3], strict=True))
    assert all(np.array_equal(fa[k], fb[k]) for fa, fb in zip(A[3], B[3], strict=True) for k in fa)
    assert A[4] == B[4]
    assert A[5].keys() == B[5].keys() and all(np.array_equal(A[5][t], B[5][t]) for t in A[5])


class _NoTracking:
    def __init__(self, *args, **kwargs):
        raise AssertionError("the clip was tracked again")


def test_a_finished_analysis_is_replayed_not_tracked_again(tmp_path, monkeypatch):
    import tssw.landmarks
    from app.workers import analysis
    from tssw.video import open_video

    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))
    with open_video(str(SAMPLE)) as r:
        n = r.info.frame_count
    first = list(analysis.landmark_analysis(str(SAMPLE)))
    (entry,) = (tmp_path / "cache").glob("*.analysis.npz")
    with monkeypatch.context() as m:
        m.setattr(tssw.landmarks, "FaceTracker", _NoTracking)
        again = list(analysis.landmark_analysis(str(SAMPLE)))
    _same(first, again, n)
    assert sum(i[0] == "points" for i in again) < sum(i[0] == "points" for i in first)
    assert [i for i in again if i[0] == "progress"][-1] == ("progress", n, n)

    # `tssw cache clear` empties the editor's entries too
    from tssw.landmarks import cache

    assert entry in cache.entries()


def test_a_damaged_entry_is_analysed_again_and_a_cancelled_analysis_kept_nowhere(
    tmp_path, monkeypatch
):
    from app.workers import analysis
    from tssw.video import open_video

    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))
    clip = tmp_path / "clip.mpg"
    shutil.copy(SAMPLE, clip)
    with open_video(str(clip)) as r:
        n = r.info.frame_count
    gen = analysis.landmark_analysis(str(clip))
    for _ in range(3):
        next(gen)
    gen.close()  # the user cancelled (or opened another clip)
    assert not list((tmp_path / "cache").glob("*.analysis.npz"))

    first = list(analysis.landmark_analysis(str(clip)))
    (entry,) = (tmp_path / "cache").glob("*.analysis.npz")
    good = entry.read_bytes()
    with np.load(entry) as d:  # well-formed, but one frame short: not of this clip
        arrays = {k: d[k] for k in d.files}
    arrays["points"] = arrays["points"][:-1]
    for damaged in (good[: len(good) // 2], None):
        if damaged is None:
            with open(entry, "wb") as f:
                np.savez(f, **arrays)
        else:
            entry.write_bytes(damaged)
        again = list(analysis.landmark_analysis(str(clip)))  # tracked again
        _same(first, again, n)
        assert sum(i[0] == "points" for i in again) == sum(i[0] == "points" for i in first)
        assert entry.read_bytes() == good  # and kept whole again


def test_the_editor_opens_an_analysed_clip_again_without_tracking(qtbot, tmp_path, as_user):  # noqa: F811
    start, answers = as_user
    clip = tmp_path / "interview.mpg"
    shutil.copy(SAMPLE, clip)
    win = start([str(clip)])
    p = win.project
    qtbot.waitUntil(lambda: p.info is not None and p.analysed.all(), timeout=60_000)
    qtbot.waitUntil(lambda: win.session.analysis_worker is None, timeout=60_000)
    detected, faces = p.detected.copy(), [dict(f) for f in p.faces]
    win.close()
    assert list((tmp_path / "cache").glob("*.analysis.npz"))

    again = start([str(clip)])
    q = again.project
    qtbot.waitUntil(lambda: q.info is not None and q.analysed.all(), timeout=60_000)
    assert np.array_equal(q.detected, detected, equal_nan=True)
    assert [f.keys() for f in q.faces] == [f.keys() for f in faces]
    assert not q.dirty
