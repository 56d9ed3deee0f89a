"""Editor scrubbing on a long-GOP clip: the proxy is made on a worker, swapped in, said in
the status bar, and every frame it shows is the clip's frame (not a neighbour)."""

from __future__ import annotations

import numpy as np

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)
from tests.video_clips import make_clip


def test_long_gop_clip_scrubs_on_a_proxy(qtbot, window, tmp_path, monkeypatch):  # noqa: F811
    import tssw.video.proxy as proxy
    from tssw.video import open_video

    monkeypatch.setenv("TSSW_PROXIES", str(tmp_path / "proxies"))
    # A small clip stands for a long-GOP 720p one: the GOP limit is scaled to its area.
    monkeypatch.setattr(proxy, "MAX_GOP_720P", 1)
    clip = make_clip(tmp_path / "phone.mp4", n=90, gop=80, options={"x264-params": "scenecut=0"})
    win = window
    drop_file(qtbot, win, clip)
    wait_open(qtbot, win)
    assert win.project.info is not None, win.messages
    qtbot.waitUntil(lambda: win.session.proxy_in_use, timeout=60_000)
    assert win.proxy_label.isVisible()
    assert "proxy" in win.proxy_label.text() and "80" in win.proxy_label.text()
    shown = {}
    win.session.frame_shown.connect(lambda t, o, e: shown.__setitem__(t, o))
    with open_video(clip) as src:
        for t in (70, 3, 55, 89, 41):
            win.project.set_frame(t)
            qtbot.waitUntil(lambda t=t: t in shown, timeout=10_000)
            mine, theirs = shown[t].astype(int), src.frame(t).astype(int)
            assert np.abs(mine - theirs).mean() < 3.0, t
            assert np.abs(mine - src.frame(t - 1).astype(int)).mean() > 5, t


def test_short_gop_clip_needs_no_proxy(qtbot, window, tmp_path, monkeypatch):  # noqa: F811
    monkeypatch.setenv("TSSW_PROXIES", str(tmp_path / "proxies"))
    clip = make_clip(tmp_path / "short.mp4", n=40, gop=12)
    win = window
    drop_file(qtbot, win, clip)
    wait_open(qtbot, win)
    qtbot.waitUntil(lambda: win.session.proxy_worker is None, timeout=60_000)
    assert not win.session.proxy_in_use and not win.proxy_label.isVisible()
    assert not (tmp_path / "proxies").exists()
