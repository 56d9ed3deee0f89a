"""Editor playback: edited frames rendered ahead into the render cache, shown at the clip's
rate inside a looped in/out range (100% edited once cached), the cache bar on the timeline,
invalidation by a parameter change, and playing on without an audio device."""

from __future__ import annotations

import time

import cv2
import numpy as np

from app.workers.export import start_export

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)

A, B = 20, 44  # the in/out range played (inclusive)


def _cached(win) -> np.ndarray:
    return win.timeline.cached_frames()


def test_cached_range_plays_all_edited_at_the_clip_rate(qtbot, window, tmp_path):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p = win.project
    p.set_frame(A)
    p.set_in_point(A)
    p.set_out_point(B)
    # frames the cache rendered around the playhead before the range was set (on a loaded
    # machine frame 0 can be done first), and at most one frame in flight then
    early = _cached(win).copy()
    qtbot.waitUntil(lambda: _cached(win)[A : B + 1].all(), timeout=60_000)
    # The cache bar covers the rendered range only (rendering stays inside in/out).
    outside = _cached(win) & ~early
    outside[A : B + 1] = False
    assert outside.sum() <= 1, np.flatnonzero(outside)
    # Preview = export: the cached frames are the frames the export writes (lossless
    # H.264, compared in luma: yuv420p halves the chroma).
    out = tmp_path / "whole.mp4"
    job = start_export(win, str(out), (0, p.frame_count), crf=0)
    qtbot.waitUntil(lambda: job.result is not None, timeout=120_000)
    from tssw.video import open_video

    def luma(img):
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(int)

    with open_video(out) as exported, open_video(p.info.path) as source:
        for t in (A, A + 7, B):
            cached = luma(win.session.render.frame(t))
            written, original = luma(exported.frame(t)), luma(source.frame(t))
            edited = np.abs(cached - original) > 8
            assert edited.sum() > 100, "the cached frame is edited"
            # the codec's round trip, measured where nothing is edited
            still = np.abs(cached - original) == 0
            floor = np.abs(written - original)[still]
            err = np.abs(cached - written)[edited]
            assert err.mean() <= floor.mean() + 0.5 and err.max() <= floor.max() + 1, t

    shown = []
    win.session.frame_shown.connect(
        lambda t, o, e: shown.append((t, e is not None, time.perf_counter()))
    )
    win.toggle_play()
    assert win.playback.playing and win.session.playing
    fps = float(p.info.fps)
    span = (B - A + 1) / fps
    t0 = time.perf_counter()
    qtbot.waitUntil(lambda: time.perf_counter() - t0 > 1.6 * span, timeout=30_000)
    achieved = win.playback.achieved_fps
    win.toggle_play()
    frames = [t for t, _, _ in shown]
    assert all(A <= t <= B for t in frames), "playback stays inside the loop"
    steps = np.diff(frames)
    assert (steps < 0).any(), "the out point wraps to the in point"
    assert all(edited for _, edited, _ in shown), "every shown frame was edited"
    assert win.playback.edited_fraction == 1.0
    # At the clip's rate: the clip time shown advances with the wall clock (a loaded
    # runner drops frames, it never slows down); the display rate itself is the bench's.
    advanced = np.mod(steps, B - A + 1).sum() / fps
    elapsed = shown[-1][2] - shown[0][2]
    assert 0.8 < advanced / elapsed < 1.2, (advanced, elapsed)
    assert achieved >= 0.3 * fps, f"{achieved:.1f} fps of {fps}"
    assert "100% edited" in win.fps_label.text()
    # No audio output on CI/offscreen: the reason is known and playback went on without it.
    assert win.playback.audio.available or win.playback.audio.reason

    # alpha is not used by the default method's per-frame MBA: moving it keeps the cache.
    assert p.method == "smooth"
    win.solver_panel.alpha.setValue(p.alpha + 0.3)
    assert _cached(win)[A : B + 1].all() and win.session.render.frame(A) is not None
    # A change of the edit makes every cached frame stale at once, then they are re-rendered.
    c = win.mode_panel.controls["expression"]["c"]
    c.setValue(c.value() + 0.3)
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


def test_sound_starts_at_the_playhead_and_follows_the_loop(qtbot, window):  # noqa: F811
    """The QtMultimedia player (forced on: CI has no audio output) is seeked to the in
    point when playback wraps. Skipped where QtMultimedia's backend cannot load."""
    import pytest

    pytest.importorskip("PySide6.QtMultimedia")
    from tests.app_fixtures import SAMPLE, drop_file, wait_open

    win = window
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    p, pb = win.project, win.playback
    pb.audio.force = True
    pb.audio.set_clip(p.info.path, p.info.has_audio)
    assert pb.audio.available, pb.audio.reason
    fps = float(p.info.fps)
    p.set_in_point(25)
    p.set_out_point(34)
    p.set_frame(25)
    starts = []
    player = pb.audio.player
    player.positionChanged.connect(lambda ms: starts.append(ms / 1000.0))
    win.toggle_play()
    qtbot.waitUntil(lambda: bool(starts), timeout=5_000)
    assert abs(starts[0] - 25 / fps) < 0.1, starts[:3]
    shown = []
    win.session.frame_shown.connect(lambda t, *_: shown.append(t))
    qtbot.waitUntil(lambda: 34 in shown and shown[-1] < 30, timeout=10_000)  # wrapped
    win.toggle_play()
    # after the wrap the sound was seeked back to the in point (not on to 35 / fps)
    assert min(starts[len(starts) // 2 :]) < 30 / fps, starts
    assert pb.audio.player.playbackState() != pb.audio.player.PlaybackState.PlayingState
