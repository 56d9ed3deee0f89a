"""Editor playback: edited frames rendered ahead into the render cache, shown at the clip's
rate inside a looped in/out range (100% edited once cached), the cache bar on the timeline,
invalidation by a parameter change, and playing on without an audio device."""

from __future__ import annotations

import time

import numpy as np

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_preview,
    window,
)

A, B = 20, 44  # the in/out range played (inclusive)


def _cached(win) -> np.ndarray:
    return win.timeline.cached_frames()


def test_cached_range_plays_all_edited_at_the_clip_rate(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p = win.project
    p.set_frame(A)
    p.set_in_point(A)
    p.set_out_point(B)
    qtbot.waitUntil(lambda: _cached(win)[A : B + 1].all(), timeout=60_000)
    # The cache bar covers the rendered range only (rendering stays inside in/out).
    assert not _cached(win)[:A].any() and not _cached(win)[B + 1 :].any()
    # A cached frame is the edited frame the preview shows for it.
    r = wait_preview(qtbot, win, A)
    cached = win.session.render.frame(A)
    assert np.abs(cached.astype(int) - r.edited.astype(int)).max() <= 2
    assert np.count_nonzero(np.any(cached != win.session.original, axis=2)) > 100

    shown = []
    win.session.frame_shown.connect(lambda t, o, e: shown.append((t, e is not None)))
    win.toggle_play()
    assert win.playback.playing and win.session.playing
    span = (B - A + 1) / float(p.info.fps)
    t0 = time.perf_counter()
    qtbot.waitUntil(lambda: time.perf_counter() - t0 > 1.5 * span, timeout=30_000)
    fps = win.playback.achieved_fps
    win.toggle_play()
    frames = [t for t, _ in shown]
    assert all(A <= t <= B for t in frames), "playback stays inside the loop"
    wrap = frames.index(B) if B in frames else -1
    assert wrap >= 0 and A in frames[wrap:], "the out point wraps to the in point"
    assert all(edited for _, edited in shown), "every shown frame was edited"
    assert win.playback.edited_fraction == 1.0
    assert fps >= 0.85 * float(p.info.fps), f"{fps:.1f} fps of {float(p.info.fps)}"
    assert "100% edited" in win.fps_label.text()
    # No audio output on CI/offscreen: the reason is known and playback went on without it.
    assert win.playback.audio.available or win.playback.audio.reason

    # A parameter change makes every cached frame stale at once, then they are re-rendered.
    win.solver_panel.alpha.setValue(p.alpha + 0.3)
    assert not _cached(win).any()
    assert win.session.render.frame(A) is None
    qtbot.waitUntil(lambda: _cached(win)[A : A + 5].all(), timeout=60_000)


def test_uncached_playback_says_it_shows_unedited_frames(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.session.render.stop_rendering()
    win.session._render_timer.stop()
    win.session.render.retarget(None)  # nothing cached, nothing rendering
    win.project.set_frame(0)
    win.toggle_play()
    qtbot.waitUntil(lambda: win.playback.shown >= 10, timeout=20_000)
    fraction = win.playback.edited_fraction
    text = win.fps_label.text()
    win.toggle_play()
    assert fraction < 1.0
    assert "render cache is still filling" in text
