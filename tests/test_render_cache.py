"""The rendered-frame cache (bounded memory + disk LRU, fingerprints) and its render-ahead
thread, and the all-intra scrub proxy of a long-GOP clip."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from tests.video_clips import make_clip
from tssw.render_cache import RenderAhead, RenderCache, ahead_order, fingerprint


def _frame(t: int, size=(32, 48)) -> np.ndarray:
    return np.full((*size, 3), t % 256, np.uint8)


def test_fingerprint_follows_every_part():
    pts = np.zeros((5, 68, 2))
    base = fingerprint("expression", (("c", 0.5),), 0.8, pts, {3: np.ones((7, 2))})
    assert base == fingerprint("expression", (("c", 0.5),), 0.8, pts.copy(), {3: np.ones((7, 2))})
    moved = pts.copy()
    moved[2, 10, 0] = 0.25  # one hand edit of one landmark
    assert fingerprint("expression", (("c", 0.5),), 0.8, moved, {3: np.ones((7, 2))}) != base
    assert fingerprint("expression", (("c", 0.6),), 0.8, pts, {3: np.ones((7, 2))}) != base
    assert fingerprint("expression", (("c", 0.5),), 0.8, pts, {4: np.ones((7, 2))}) != base


def test_memory_bound_spills_to_disk_and_invalidates():
    one = _frame(0).nbytes
    cache = RenderCache(max_bytes=3 * one, disk_bytes=4 * one)
    try:
        for t in range(10):
            cache.put(t, "a", _frame(t))
        assert cache.nbytes <= 3 * one
        # 3 in memory, the 4 next most recent on disk, the oldest 3 dropped.
        np.testing.assert_array_equal(cache.frames("a"), np.arange(3, 10))
        assert cache.get(0, "a") is None
        back = cache.get(4, "a")  # from disk, bit-exact, promoted to memory
        np.testing.assert_array_equal(back, _frame(4))
        assert cache.stats["disk_hits"] == 1
        assert cache.get(4, "b") is None, "another fingerprint never hits"
        cache.put(1, "b", _frame(1))
        cache.invalidate(keep="b")
        np.testing.assert_array_equal(cache.frames("a"), [])
        np.testing.assert_array_equal(cache.frames("b"), [1])
        folder = cache._folder
    finally:
        cache.close()
    assert folder is not None and not __import__("os").path.exists(folder)


def test_ahead_order_wraps_inside_the_loop():
    np.testing.assert_array_equal(ahead_order(7, 5, 10, True), [7, 8, 9, 5, 6])
    np.testing.assert_array_equal(ahead_order(7, 5, 10, False), [7, 8, 9])
    np.testing.assert_array_equal(ahead_order(2, 5, 10, True), [2, 3, 4, 5, 6, 7, 8, 9])


class _Renderer:
    """A renderer whose output depends on its parameter: a real function of (t, gain)."""

    def __init__(self, gain: int, log: list) -> None:
        self.gain, self.log = gain, log

    def render(self, t: int) -> np.ndarray:
        self.log.append(t)
        time.sleep(0.002)
        return _frame(t * self.gain)


def _wait(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return False


def test_render_ahead_fills_from_the_playhead_and_follows_new_parameters():
    cache = RenderCache(max_bytes=64 * _frame(0).nbytes)
    done, log = [], []
    ahead = RenderAhead(cache, on_rendered=lambda t, fp: done.append((t, fp)))
    try:
        ahead.move(12)
        ahead.set_job("g1", lambda: _Renderer(1, log), 10, 20, loop=True)
        assert _wait(lambda: ahead.idle)
        assert log[:3] == [12, 13, 14], "rendering starts at the playhead"
        assert sorted(log) == list(range(10, 20))
        np.testing.assert_array_equal(cache.get(15, "g1"), _frame(15))
        # New parameters: a new renderer, frames of the new fingerprint, old ones freed.
        cache.invalidate(keep="g2")
        log.clear()
        ahead.set_job("g2", lambda: _Renderer(3, log), 10, 20, loop=True, limit=4)
        assert _wait(lambda: ahead.idle)
        assert log == [12, 13, 14, 15], "limit caps how far ahead it renders"
        np.testing.assert_array_equal(cache.get(13, "g2"), _frame(39))
        assert cache.get(13, "g1") is None
        ahead.move(16)  # the playhead moved on: it renders the next four
        assert _wait(lambda: ahead.idle and len(log) == 8)
        assert log[4:] == [16, 17, 18, 19]
    finally:
        assert ahead.stop()


def test_render_error_ends_the_job_not_the_thread():
    errors, gate = [], threading.Event()

    class Broken:
        def render(self, t):
            raise ValueError("no template")

    cache = RenderCache()
    ahead = RenderAhead(cache, on_error=lambda text: (errors.append(text), gate.set()))
    try:
        ahead.set_job("x", Broken, 0, 5)
        assert gate.wait(5)
        assert errors == ["ValueError: no template"]
        log = []
        ahead.set_job("y", lambda: _Renderer(1, log), 0, 5)
        assert _wait(lambda: ahead.idle and len(log) == 5)
    finally:
        assert ahead.stop()


def test_long_gop_proxy_is_all_intra_and_frame_exact(tmp_path, monkeypatch):
    from tssw.video import open_video
    from tssw.video.proxy import existing_proxy, longest_gop, make_proxy, needs_proxy

    monkeypatch.setenv("TSSW_PROXIES", str(tmp_path / "proxies"))
    fixed_gop = {"x264-params": "scenecut=0"}
    clip = make_clip(tmp_path / "long.mp4", n=160, gop=150, size=(640, 480), options=fixed_gop)
    short = make_clip(tmp_path / "short.mp4", n=160, gop=100, size=(320, 240), options=fixed_gop)
    with open_video(clip) as r, open_video(short) as s:
        assert longest_gop(r) == 150 and needs_proxy(r)
        # the same decoding cost rule: a 4x smaller frame may have a longer GOP
        assert longest_gop(s) == 100 and not needs_proxy(s)
    seen = []
    out = make_proxy(clip, progress=lambda d, n: seen.append((d, n)))
    assert seen[-1] == (160, 160)
    assert existing_proxy(clip, 160) == out
    with open_video(clip) as src, open_video(out) as prox:
        assert longest_gop(prox) == 1
        assert prox.info.frame_count == 160
        for t in (0, 41, 159):
            diff = np.abs(src.frame(t).astype(int) - prox.frame(t).astype(int))
            assert diff.mean() < 3.0, f"frame {t} of the proxy is another frame"
        # frame 41's neighbours differ from it by far more than the proxy's loss
        assert np.abs(src.frame(40).astype(int) - prox.frame(41).astype(int)).mean() > 5
    assert make_proxy(clip) == out, "a second call reuses the proxy"


def test_cancelled_proxy_leaves_nothing(tmp_path, monkeypatch):
    from tssw.errors import Cancelled
    from tssw.video.proxy import make_proxy, proxy_path

    monkeypatch.setenv("TSSW_PROXIES", str(tmp_path / "proxies"))
    clip = make_clip(tmp_path / "long.mp4", n=40, gop=40)
    stop = threading.Event()
    with pytest.raises(Cancelled):
        make_proxy(clip, progress=lambda d, n: d >= 10 and stop.set(), cancel=stop)
    assert not proxy_path(clip).exists()
    assert not any((tmp_path / "proxies").iterdir())
