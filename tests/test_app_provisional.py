"""Preview while the landmark analysis is still running (issue 8 item 1's causal variant;
issue 10: playback right after opening showed 0% edited frames).

Until the analysis ends the preview smooths the frames analysed so far causally
(``tssw.temporal.CausalSmoother``, One Euro on pose and shape: it never needs a frame that
is not analysed yet) and says it is provisional; playback shows those previews, edited.
Once the clip is analysed the preview is the export's zero-lag track again.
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


def _long_clip(path) -> str:
    """The sample forwards and backwards, three times: 450 frames of one shot, so the
    analysis (in its own process, ~100 frames a second here) runs long enough to be
    watched."""
    from tssw.video import VideoWriter

    s = list(sample_frames())
    frames = (s + s[::-1]) * 3
    writer = VideoWriter(str(path), s[0].shape[1], s[0].shape[0], 25, crf=12)
    for f in frames:
        writer.write(f)
    writer.close()
    return str(path)


def _preview_at(qtbot, win, t, provisional, timeout=30_000):
    s = win.session

    def ready():
        r = s.result
        return r is not None and r.t == t and r.P is not None and r.provisional == provisional

    qtbot.waitUntil(ready, timeout=timeout)
    return s.result


def test_preview_is_causal_and_provisional_until_the_analysis_ends(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.engine import method_clip
    from tssw.temporal import CausalSmoother

    win = window
    drop_file(qtbot, win, _long_clip(tmp_path / "long.mp4"))
    wait_open(qtbot, win)
    s, p = win.session, win.project
    qtbot.waitUntil(lambda: p.analysed[:40].all(), timeout=60_000)
    p.set_frame(20)
    r = _preview_at(qtbot, win, 20, provisional=True)
    assert s.analysis_worker is not None, "the clip was analysed before the test could look"
    assert "provisional" in win.solver_panel.status.text()
    # The control points are the causal smoother's output at frame 20: frames 0..20 only.
    smoother = CausalSmoother(float(p.info.fps))
    want = [smoother(p.detected[t]) for t in range(21)][-1]
    assert np.allclose(r.Q[:68], want, atol=1e-9)
    assert not np.array_equal(r.edited, s.original)  # edited, not the raw frame

    # Playing analysed frames while the analysis goes on shows them edited (was 0%): each
    # with its provisional preview, as fast as those come.
    qtbot.waitUntil(lambda: p.analysed[:100].all(), timeout=60_000)
    p.set_frame(20)
    win.toggle_play()
    qtbot.wait(2500)  # the playhead stays below frame 90
    edited, shown = win.playback.edited_fraction, win.playback.shown
    win.toggle_play()
    assert s.analysis_worker is not None, "the clip was analysed before the test could look"
    assert shown >= 2 and edited == 1.0, (shown, edited)

    # Once analysed: the export's zero-lag track, no longer provisional.
    qtbot.waitUntil(lambda: s.analysis_worker is None, timeout=120_000)
    p.set_frame(20)
    final = _preview_at(qtbot, win, 20, provisional=False)
    assert "provisional" not in win.solver_panel.status.text()
    spec = s.spec()
    clip = method_clip(spec, (p.info.height, p.info.width), p.info.fps)
    assert np.allclose(final.Q[:68], clip.control_points(20)[:68], atol=1e-9)
    assert not np.allclose(final.Q[:68], want, atol=1e-3)  # zero-lag differs from causal
