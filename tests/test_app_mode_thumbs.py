"""Editor: the mode panel shows the makeup template's and the replacement source's faces as
thumbnails (the face cropped from the photo, or from the clip's middle frame), says when a
photo has no face, and follows an undo of the choice."""

from __future__ import annotations

import cv2
import numpy as np

from app.project.model import MODES

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: F401
    isolated_settings,
    no_dangling_threads,
    window,
)
from tests.video_clips import SAMPLE


def _shown(label) -> bool:
    pix = label.pixmap()
    return pix is not None and not pix.isNull()


def test_template_and_source_faces_show_as_thumbnails(qtbot, window, tmp_path):  # noqa: F811
    from tssw.video import open_video

    win, panel = window, window.mode_panel
    with open_video(SAMPLE) as video:
        frame = video.frame(10)
    photo = tmp_path / "face.png"
    cv2.imwrite(str(photo), frame)
    blank = tmp_path / "wall.png"
    cv2.imwrite(str(blank), np.full((200, 260, 3), 128, np.uint8))
    panel.buttons.button(MODES.index("makeup")).click()
    assert win.project.mode == "makeup"
    assert panel.template_thumb.text() == "none" and not _shown(panel.template_thumb)
    assert win.use_template(str(photo))
    qtbot.waitUntil(lambda: _shown(panel.template_thumb), timeout=30_000)
    assert panel.thumb_faces["template"] is True
    assert panel.template_label.text() == "face.png"
    pix = panel.template_thumb.pixmap()
    # The face, cropped: the crop is about square (the frame is 360x288, 5:4).
    assert max(pix.width(), pix.height()) == 96 and abs(pix.width() - pix.height()) < 20
    assert win.use_template(str(blank))
    qtbot.waitUntil(lambda: "template" in panel.thumb_faces, timeout=30_000)
    assert panel.thumb_faces["template"] is False
    assert panel.template_label.text() == "wall.png\n(no face found in it)"
    win.actions["undo"].trigger()  # back to the face photo
    assert win.project.mode_params["makeup"]["template"] == str(photo)
    qtbot.waitUntil(lambda: panel.thumb_faces.get("template") is True, timeout=30_000)
    # The replacement source: its middle frame's face.
    win.session.use_source(str(SAMPLE))
    qtbot.waitUntil(lambda: _shown(panel.source_thumb), timeout=30_000)
    assert panel.thumb_faces["source"] is True
    assert panel.source_label.text() == SAMPLE.name
