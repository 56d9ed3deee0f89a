"""While an export runs the editor's own process stays quiet (issue 10: GUI stall < 100 ms
during export): the render runs in a child process, and the in-process work that holds
the GIL the GUI thread needs (the per-frame curves' warp analysis, rendering ahead) stops
for the export and resumes after it, so the curves still get finished."""

from __future__ import annotations

from PySide6.QtCore import QTimer

from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)


def test_export_pauses_in_process_work_and_resumes_the_curves(qtbot, window, tmp_path):  # noqa: F811
    import numpy as np

    from app.workers.export import start_export

    win = window
    open_sample(qtbot, win)
    s = win.session
    # The curves' analysis starts shortly after the landmarks: be in the middle of it.
    qtbot.waitUntil(lambda: s.warp_worker is not None, timeout=10_000)
    job = start_export(win, str(tmp_path / "out.mp4"), (0, win.project.frame_count))
    assert job is not None
    assert s.warp_worker is None  # stopped at once, not after the export
    busy = []

    def probe():
        if not job.ended:
            busy.append((s.warp_worker is not None, not s.render.ahead.idle))

    timer = QTimer(interval=20)
    timer.timeout.connect(probe)
    timer.start()
    p = win.project
    p.set_frame(40)  # the user keeps working meanwhile: frames show, nothing renders ahead
    p.set_params(alpha=1.5)
    with qtbot.waitSignal(job.finished, timeout=120_000) as blocker:
        pass
    timer.stop()
    assert blocker.args[0], blocker.args[1]
    assert len(busy) > 5
    assert not any(w for w, _ in busy), "the warp analysis ran during the export"
    assert not any(r for _, r in busy), "the render cache rendered during the export"
    # Afterwards the curves are computed for the current parameters, for every frame.
    with qtbot.waitSignal(s.warp_done, timeout=120_000):
        pass
    jitter = win.curves.values["jitter"]
    assert np.isfinite(jitter[1:]).mean() > 0.9
