"""Editor: on frames where the analysis found no face (a face of ~40 px, below its smallest),
a box dragged on the viewer finds it; the face becomes the frame's landmarks (one undo step,
named in the Edit menu), the tracker follows it through the next frames, the project file
keeps it and the export's landmarks include it."""

from __future__ import annotations

from fractions import Fraction

import av
import numpy as np
from PySide6.QtCore import QPoint, QPointF, Qt

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: F401
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)
from tests.test_landmarks_face_box import AT, SCALE, small_face_frame
from tests.video_clips import SAMPLE

N = 8


def _small_face_clip(path):
    from tssw.video import open_video

    with open_video(SAMPLE) as video, av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=Fraction(25))
        stream.width, stream.height, stream.pix_fmt = 640, 480, "yuv420p"
        stream.options = {"crf": "12"}
        for i in range(N):
            frame = av.VideoFrame.from_ndarray(small_face_frame(video.frame(10 + i)), "bgr24")
            frame.pts = i
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode(None):
            out.mux(packet)
    return path


def _drag_box(qtbot, viewer, x0, y0, x1, y1) -> None:
    vp = viewer.viewport()
    a = viewer.mapFromScene(QPointF(x0, y0))
    b = viewer.mapFromScene(QPointF(x1, y1))
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=a)
    qtbot.mouseMove(vp, (a + b) / 2)
    qtbot.mouseMove(vp, b)
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=QPoint(b))


def test_a_drawn_box_seeds_the_tracker(qtbot, window, tmp_path):  # noqa: F811
    from app.project import io

    win = window
    clip = _small_face_clip(tmp_path / "small_face.mp4")
    drop_file(qtbot, win, clip)
    wait_open(qtbot, win)
    p = win.project
    qtbot.waitUntil(lambda: p.analysed.all() and win.session.analysis_worker is None,
                    timeout=60_000)  # fmt: skip
    assert len(p.no_face_frames()) == N  # the analysis missed the small face everywhere
    t = 2
    p.set_frame(t)
    qtbot.waitUntil(lambda: win.session.original_t == t, timeout=10_000)
    assert win.viewer.box.active  # no face here: a drag draws a box
    # The face's box (about 40 px) in frame pixels, drawn loosely as a user would.
    x0, y0 = AT[0] + 93 * SCALE - 6, AT[1] + 120 * SCALE - 8
    x1, y1 = AT[0] + 218 * SCALE + 5, AT[1] + 246 * SCALE + 4
    _drag_box(qtbot, win.viewer, x0, y0, x1, y1)
    qtbot.waitUntil(lambda: t in p.landmark_edits, timeout=30_000)
    pts = p.landmark_edits[t]
    assert np.isfinite(pts).all()
    centre = pts.mean(axis=0)
    assert x0 < centre[0] < x1 and y0 < centre[1] < y1, centre
    assert not win.viewer.box.active  # the frame has its face now
    # The frame's line gives the box fit's confidence, not the (missed) detection's 0.00.
    conf = win.edit_panel.box_fits[t][1]
    assert 0.0 < conf <= 1.0
    info = win.edit_panel.info.text()
    assert f"face box, confidence {conf:.2f}" in info and "0.00" not in info, info
    assert f"confidence {conf:.2f}" in win.statusBar().currentMessage()
    assert win.actions["undo"].text() == f"&Undo Face box (frame {t})"
    # The tracker follows the face through the next frames (same undo step).
    qtbot.waitUntil(lambda: not win.session.retracker.running, timeout=60_000)
    later = p.detected[t + 1 :]
    assert np.isfinite(later).all(), np.isfinite(later[:, 0, 0])
    assert np.abs(later.mean(axis=1) - centre).max() < 6  # a still head
    # Saved with the project; the export's landmarks have it.
    data = io.to_dict(p)
    assert str(t) in data["landmark_edits"]
    spec = win.session.spec()
    assert np.isfinite(np.asarray(spec.points)[t:]).all()
    # One undo takes the box's face and the re-tracked frames back.
    win.actions["undo"].trigger()
    assert t not in p.landmark_edits and np.isnan(p.detected[t + 1 :]).all()
    assert win.viewer.box.active
    assert "no face found" in win.edit_panel.info.text()
    # A hand drag on a frame says "manual", not a detection's confidence.
    p.set_landmark_edit(t, pts + 1.0)
    assert "confidence: manual" in win.edit_panel.info.text()
