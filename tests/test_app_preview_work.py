"""The preview does only the work a change needs (issue 10: slider -> preview <= 50 ms,
scrub <= 50 ms), measured by what is computed, not by the clock:

- a parameter moved on the frame on screen computes a preview but fetches no frame again;
- alpha and beta, unused by the default method's per-frame MBA, recompute nothing (the
  edited frame on screen is the answer) and keep the render cache and the curves;
- the curves' warp analysis waits while the user scrubs, and goes on after.
"""

from __future__ import annotations

import time

import numpy as np

from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_preview,
    window,
)


def test_parameter_moves_compute_only_what_changes(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    s, p = win.session, win.project
    p.set_frame(30)
    before = wait_preview(qtbot, win)
    frames, previews = [], []
    s.frame_shown.connect(lambda t, *_: frames.append(t))
    s.preview_shown.connect(lambda req, res: previews.append(res))
    # The edit's strength: a new preview of frame 30, the frame itself is not re-read.
    c = win.mode_panel.controls["expression"]["c"]
    c.setValue(c.value() + 0.4)
    after = wait_preview(qtbot, win)
    assert previews and previews[-1] is after and after.t == 30
    assert not np.array_equal(after.edited, before.edited)
    assert frames == []
    # alpha under the default method: answered at once with the frame on screen.
    assert p.method == "smooth"
    qtbot.waitUntil(lambda: s.warp_worker is None and s._warp_done_key is not None, timeout=60_000)
    n = len(previews)
    win.solver_panel.alpha.setValue(p.alpha + 1.0)
    assert s._last_answered.preview == s.spec()  # answered synchronously
    qtbot.wait(300)
    assert len(previews) == n and s.result is after and frames == []
    qtbot.wait(1000)  # past the curves' debounce: they are the same, not recomputed
    assert s.warp_worker is None
    # Under TSSW alpha matters: a preview is computed.
    p.set_params(method="tssw")
    wait_preview(qtbot, win)
    n = len(previews)
    win.solver_panel.alpha.setValue(p.alpha + 1.0)
    wait_preview(qtbot, win)
    assert len(previews) > n


def test_curves_wait_while_the_user_scrubs(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    s, p = win.session, win.project
    qtbot.waitUntil(lambda: s.warp_worker is not None, timeout=10_000)
    values = []
    s.warp_value.connect(lambda item: values.append((time.perf_counter(), item[1])))
    t0 = time.perf_counter()
    for k in range(15):  # a scrub: the playhead moves every 100 ms for 1.5 s
        p.set_frame((7 * k) % p.frame_count)
        qtbot.wait(100)
    t1 = time.perf_counter()
    # After the frame in progress (at most a few hundred ms), nothing until the user stops.
    late = [t for when, t in values if t0 + 0.5 < when < t1]
    assert late == [], f"{len(late)} curve values computed during the scrub"
    with qtbot.waitSignal(s.warp_done, timeout=120_000):
        pass
    assert np.isfinite(win.curves.values["jitter"][1:]).mean() > 0.9
