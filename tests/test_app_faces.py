"""Editor: on a two-face clip the user picks the face to edit by clicking its outline."""

from __future__ import annotations

import json

import numpy as np
from PySide6.QtCore import QPoint, Qt

from tests.app_fixtures import SAMPLE, as_user, no_dangling_threads  # noqa: F401


def _two_face_clip(path, frames=16):
    """The sample side by side with its mirror image: two faces, 720x288."""
    from tssw.video import VideoWriter, open_video

    with open_video(str(SAMPLE)) as reader:
        writer = VideoWriter(str(path), 720, 288, reader.info.fps)
        for _, frame in reader.frames(0, frames):
            writer.write(np.concatenate([frame, frame[:, ::-1]], axis=1))
        writer.close()


def test_click_a_face_outline_to_edit_that_face(qtbot, tmp_path, as_user):  # noqa: F811
    clip = tmp_path / "two.mp4"
    _two_face_clip(clip)
    start, answers = as_user
    win = start([str(clip)])
    p, v, s = win.project, win.viewer, win.session

    def analysed():
        return p.info is not None and p.analysed.all() and s.analysis_worker is None

    qtbot.waitUntil(analysed, timeout=90_000)
    p.set_frame(5)
    qtbot.waitUntil(lambda: v._size == (288, 720), timeout=10_000)
    assert len(p.faces[5]) == 2, p.faces[5]
    first_side = np.nanmean(p.detected[5][:, 0]) > 360  # which half the tracker chose
    assert len(v.faces.boxes) == 2 and v.faces.chosen is not None
    (other,) = [(tid, box) for tid, box in v.faces.boxes if tid != v.faces.chosen]
    # Click the other face's outline (inside its box, off its landmarks' grab radius).
    box = other[1]
    target = v.mapFromScene(box.center().x(), box.top() + 4)
    qtbot.mouseClick(v.viewport(), Qt.MouseButton.LeftButton, pos=QPoint(target))
    assert p.face_track == other[0], "the click picked the other face"
    assert p.dirty
    qtbot.waitUntil(lambda: s.analysis_worker is not None or analysed(), timeout=5_000)
    qtbot.waitUntil(analysed, timeout=90_000)
    assert (np.nanmean(p.detected[5][:, 0]) > 360) != first_side, "the landmarks follow it"
    # Saved with the project (the export uses the project's landmarks: that face's).
    out = tmp_path / "work.json"
    assert win._save(str(out))
    assert json.loads(out.read_text())["face_track"] == other[0]
