"""Editor window as a user starts it (``app.main.main``): no resize storm at any size."""

from __future__ import annotations

import numpy as np
import pytest

from tests.app_fixtures import as_user, no_dangling_threads  # noqa: F401

MAX_RESIZES = 3  # one resize per size change, plus a scrollbar-free re-layout or two


@pytest.mark.parametrize("frame", [(288, 360), (1280, 720)])
def test_viewer_fit_never_oscillates_over_a_size_sweep(qapp, frame):
    """Every viewer size in 25 px steps: the fit never makes its own scrollbars come and
    go (before the fix 1.4-3.1 % of sizes did, forever)."""
    from app.views.resize_sweep import sweep
    from app.views.viewer import FrameViewer

    viewer = FrameViewer()
    viewer.show()
    viewer.set_frames(np.zeros((*frame, 3), np.uint8), None)
    sizes = [(w, h) for w in range(300, 1301, 25) for h in range(300, 701, 25)]
    counts = sweep(qapp, viewer, viewer.viewport(), sizes, settle_s=0.002)
    worst = max(counts, key=lambda c: c[2])
    assert worst[2] <= MAX_RESIZES, f"{worst[2]} resize events at viewer size {worst[:2]}"
    assert viewer.horizontalScrollBar().isVisible() is False
    viewer.close()


def test_window_sweep_and_default_size_stay_quiet(qapp, as_user):  # noqa: F811
    """Started as ``tssw-studio`` is, on the sample: the default window and every window
    size of a 25 px sweep give a bounded number of viewer resizes."""
    from app.views.resize_sweep import ResizeCounter, settle, sweep

    start, answers = as_user
    win = start([])
    viewer = win.viewer
    for _ in range(400):  # the sample opens on a worker; wait for its first frame
        settle(qapp, 0.05)
        if viewer._size != (0, 0):
            break
    assert viewer._size == (288, 360), answers.asked
    assert win.frame_label.text().startswith("00:00:00:00  ·  frame 1 of 75")
    win.project.set_frame(37)
    assert win.frame_label.text().startswith("00:00:01:12  ·  frame 38 of 75")
    counter = ResizeCounter(viewer.viewport())
    settle(qapp, 0.5)  # at the default size: the viewer must not keep resizing itself
    assert counter.count <= MAX_RESIZES, f"{counter.count} resizes in 0.5 s at the default size"
    sizes = [(w, 900) for w in range(1000, 1901, 25)] + [(1500, h) for h in range(600, 1001, 25)]
    counts = sweep(qapp, win, viewer.viewport(), sizes, settle_s=0.01)
    worst = max(counts, key=lambda c: c[2])
    assert worst[2] <= MAX_RESIZES, f"{worst[2]} viewer resizes at window size {worst[:2]}"


def test_expected_errors_are_one_line_and_bugs_keep_their_trace():
    """An expected error reaching the event loop is one log line (``--debug``: the trace)."""
    import subprocess
    import sys

    code = (
        "import sys; import app.main as m; m.install_error_hook({debug});"
        "from tssw.errors import TsswError\n"
        "try:\n raise TsswError('clip.mp4: cannot decode frame 12')\n"
        "except TsswError: sys.excepthook(*sys.exc_info())\n"
        "try:\n raise KeyError('bug')\n"
        "except KeyError: sys.excepthook(*sys.exc_info())\n"
    )
    plain = subprocess.run([sys.executable, "-c", code.format(debug=False)],
                           capture_output=True, text=True, check=True)  # fmt: skip
    lines = plain.stderr.splitlines()
    assert lines[0] == "tssw-studio: ERROR: clip.mp4: cannot decode frame 12"
    assert "Traceback" in lines[1] and "KeyError: 'bug'" in plain.stderr
    assert plain.stderr.count("Traceback") == 1
    debug = subprocess.run([sys.executable, "-c", code.format(debug=True)],
                           capture_output=True, text=True, check=True)  # fmt: skip
    assert debug.stderr.count("Traceback") == 2


def test_landmark_handles_keep_their_screen_size_at_any_zoom(qapp):
    """Handles are sized in screen pixels: visible on a 720p frame fitted small, not
    huge when zoomed in (they were 2 frame pixels)."""
    from app.views.viewer import FrameViewer

    viewer = FrameViewer()
    viewer.resize(640, 400)
    viewer.show()
    viewer.set_frames(np.zeros((720, 1280, 3), np.uint8), None)
    viewer.fit()
    handles = viewer.overlays["landmarks"]
    for _ in range(2):
        scale = viewer.transform().m11()
        assert abs(handles.scene_radius() * scale - handles.radius) < 1e-6
        viewer.zoom(4.0)
    assert handles.radius >= 3.0
    viewer.close()
