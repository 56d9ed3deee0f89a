"""GUI stall during open + analysis (issue 10): the landmark analysis' chunks reach the
model at most every ``ANALYSIS_APPLY_S`` (each application repaints the timeline, curves,
overlays and progress bar), with nothing lost; the timeline paints its marks and
thumbnails from one call each."""

from __future__ import annotations

import time

import numpy as np
from PySide6.QtGui import QImage

from tests.app_fixtures import (  # noqa: E402, F401
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)
from tests.video_clips import SAMPLE


def test_analysis_chunks_are_applied_together_and_completely(qtbot, window):  # noqa: F811
    from app.workers import analysis
    from app.workers.session import ANALYSIS_APPLY_S

    win = window
    p = win.project
    changes, progress = [], []
    p.landmarks_changed.connect(lambda a, b: changes.append((time.perf_counter(), a, b)))
    win.session.analysis_progress.connect(lambda done, n: progress.append(done))
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    qtbot.waitUntil(lambda: win.session.analysis_worker is None, timeout=60_000)
    n = p.frame_count
    chunks = -(-n // analysis.CHUNK)
    assert p.analysed.all()
    # Ranges are contiguous and cover the clip once.
    spans = [(a, b) for _, a, b in changes]
    assert spans[0][0] == 0 and spans[-1][1] == n
    assert all(b0 == a1 for (_, b0), (a1, _) in zip(spans, spans[1:], strict=False))
    assert len(changes) < chunks, (len(changes), chunks)
    # Never closer together than the interval (but for the last, applied at the end).
    gaps = np.diff([t for t, *_ in changes[:-1]])
    assert (gaps >= ANALYSIS_APPLY_S - 0.02).all(), gaps
    assert progress and progress[-1] == n
    # Nothing lost: the same landmarks and faces as the analysis gives, frame by frame.
    want = np.full((n, 68, 2), np.nan)
    for item in analysis.landmark_analysis(str(SAMPLE)):
        if item[0] == "points":
            want[item[1] : item[1] + len(item[2])] = item[2]
    assert np.allclose(p.detected, want, equal_nan=True, atol=1e-9)
    assert len(p.faces) == n and all(isinstance(f, dict) for f in p.faces)


def test_timeline_marks_and_thumbnails_are_painted(qtbot, window):  # noqa: F811
    from app.views.timeline import MARK_COLOURS, RULER_H, THUMB_H

    win = window
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    qtbot.waitUntil(lambda: win.session.analysis_worker is None, timeout=60_000)
    tl, p = win.timeline, win.project
    assert tl.thumbnails
    tl.set_jitter_frames(np.array([10, 11, 40]))
    image = tl.grab().toImage().convertToFormat(QImage.Format.Format_RGB32)
    colour = MARK_COLOURS["jitter"].rgb() & 0xFFFFFF
    y = RULER_H + THUMB_H + 3 + 2 + 3 * 2 + 1  # the jitter row
    hits = [x for x in range(image.width()) if image.pixel(x, y) & 0xFFFFFF == colour]
    for t in (10, 40):  # each marked frame has its mark at its column
        assert any(abs(x - tl._x(t)) <= 2 for x in hits), (t, hits[:10])
    assert not any(abs(x - tl._x(25)) <= 2 for x in hits)
    # The thumbnails' strip: not the background colour in the thumbnails' band.
    row = [image.pixel(x, RULER_H + THUMB_H // 2) & 0xFFFFFF for x in range(image.width())]
    assert len(set(row)) > 20
    assert p.frame_count > 40
