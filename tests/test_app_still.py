"""Editor: a photo opens as a one-frame clip, its face detected with upsampling."""

from __future__ import annotations

import numpy as np

from tests.app_fixtures import SAMPLE, as_user, no_dangling_threads  # noqa: F401


def test_small_photo_opens_as_a_one_frame_clip_with_its_face(qtbot, tmp_path, as_user):  # noqa: F811
    import cv2

    from tssw.video import open_video

    with open_video(str(SAMPLE)) as reader:
        frame = next(iter(reader.frames(0, 1)))[1]
    photo = tmp_path / "portrait.png"
    # 108x86: the face is ~35 px wide, below the tracker's plain detector (it finds none).
    cv2.imwrite(str(photo), cv2.resize(frame, None, fx=0.3, fy=0.3, interpolation=cv2.INTER_AREA))
    start, answers = as_user
    win = start([str(photo)])
    p = win.project
    qtbot.waitUntil(lambda: p.info is not None and p.analysed.all()
                    and win.session.analysis_worker is None, timeout=60_000)  # fmt: skip
    assert p.frame_count == 1 and (p.info.width, p.info.height) == (108, 86)
    assert np.isfinite(p.detected[0]).all(), answers.asked
    assert p.confidence[0] > 0.5
