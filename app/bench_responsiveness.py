"""Measure the editor's responsiveness and print the figures.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m app.bench_responsiveness [--quick]

A 720p clip is made from the bundled sample (upscaled, written with the engine's H.264
writer), opened in the real window, analysed, then:

- slider-to-preview latency: the expression's c is changed (from the slider's setValue), the
  time until the first preview stage (at the default per-frame method: the fold guard of
  the frame alone) and the exact one (the export's frame) reach the GUI thread; then alpha,
  which only the TSSW methods use;
- scrub latency: random frames are requested, the time until each is shown;
- the longest GUI-thread stall, from a 5 ms QTimer watchdog running throughout (the
  window's first paint, before anything is opened, is reported on its own; "with the
  editor's own threads busy" counts only gaps during which this process kept a core at
  least half busy, the others being the OS running other processes);
- window-size sweep: the window is resized in 25 px steps (widths 900-1900, heights
  600-1050) and the viewer's resize events are counted per size (a fit that toggles its own
  scrollbars shows as thousands; target: at most 3 per size).

Then a 225-frame 720p clip is played while its landmarks are still being analysed: frames
shown a second (each with its provisional preview), share shown edited, longest stall.

Then a long-GOP 720p clip (a keyframe every 250 frames, made with PyAV from the shared
``liveportrait/s18.mp4``, or from the upscaled sample when that is absent) is opened:

- scrub latency once its all-intra proxy is in use (and how long the proxy took);
- playback of a cached in/out range: achieved fps, share of frames shown edited, the
  longest GUI stall while playing;
- the longest GUI stall while the whole clip exports in the background.

Targets (issue 5): preview within 50 ms at 720p, scrub within 50 ms, stall < 100 ms.
Targets (issue 10): scrub median <= 50 ms and worst <= 150 ms on a long-GOP 720p clip; no
GUI stall > 100 ms during playback or export; a cached range plays 100% edited frames at
the clip's rate.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "resources/sample/grid_bbaf2n.mpg")
LONG_GOP_SOURCE = "/work/shared/data/videos/liveportrait/s18.mp4"
LONG_GOP = 250


def make_720p(path: str, frames: int) -> None:
    import cv2

    from tssw.video import VideoWriter, open_video

    with open_video(SAMPLE) as reader:
        writer = VideoWriter(path, 1280, 720, reader.info.fps)
        for _, frame in reader.frames(0, frames):
            # 360x288 -> 900x720, centred on a 1280x720 canvas.
            big = cv2.resize(frame, (900, 720), interpolation=cv2.INTER_CUBIC)
            canvas = np.zeros((720, 1280, 3), np.uint8)
            canvas[:, 190:1090] = big
            writer.write(canvas)
        writer.close()


def make_long_gop(path: str, fallback_720p: str) -> str:
    """Re-encode a 720p clip with a keyframe every LONG_GOP frames (audio kept); returns
    what it was made from."""
    from tssw.video import VideoWriter, open_video

    src = LONG_GOP_SOURCE if os.path.isfile(LONG_GOP_SOURCE) else fallback_720p
    with open_video(src) as reader:
        info = reader.info
        writer = VideoWriter(path, info.width, info.height, info.fps, crf=23,
                             audio_source=src if info.has_audio else None,
                             keyframe_seconds=LONG_GOP / float(info.fps))  # fmt: skip
        for _, frame in reader.frames():
            writer.write(frame)
        writer.close()
    return src


def _scrub(app, win, count: int, seed: int = 1) -> list[float]:
    """Milliseconds from set_frame to the frame shown, for random frames."""
    rng = np.random.default_rng(seed)
    shown, times = {}, []
    win.session.frame_shown.connect(lambda t, *_: shown.__setitem__("t", t))
    for t in rng.integers(0, win.project.frame_count, count):
        t = int(t)
        if t == win.project.current_frame:
            continue
        shown.clear()
        t0 = time.perf_counter()
        win.project.set_frame(t)
        wait(app, lambda t=t: shown.get("t") == t, 10)
        times.append(1e3 * (time.perf_counter() - t0))
    return times


def _slider_moves(app, s, slider, values) -> tuple[list[float], list[float]]:
    """Milliseconds from each slider value to the first preview stage with it, and to the
    final stage (the whole warm-up of a TSSW method; the same for a per-frame method)."""
    first, full = [], []
    for v in values:
        t0 = time.perf_counter()
        slider.setValue(v)
        spec = s.spec()
        wait(app, lambda spec=spec: s._last_answered is not None
             and s._last_answered.preview == spec, 10)  # fmt: skip
        first.append(1e3 * (time.perf_counter() - t0))
        wait(app, lambda: not s.result.fast_guard and (s.result.warmup >= s.warmup
             or s.result.reused_state), 10)  # fmt: skip
        full.append(1e3 * (time.perf_counter() - t0))
        wait(app, lambda: False, 0.05)  # let the user "pause" between moves
    return first, full


def make_720p_long(path: str) -> None:
    """A 720p clip of one 225-frame shot (the sample forwards, backwards, forwards), so
    that its landmark analysis lasts long enough to play it meanwhile."""
    import cv2

    from tssw.video import VideoWriter, open_video

    with open_video(SAMPLE) as reader:
        frames = [f for _, f in reader.frames()]
        fps = reader.info.fps
    writer = VideoWriter(path, 1280, 720, fps)
    canvas = np.zeros((720, 1280, 3), np.uint8)
    for frame in frames + frames[::-1] + frames:
        canvas[:, 190:1090] = cv2.resize(frame, (900, 720), interpolation=cv2.INTER_CUBIC)
        writer.write(canvas)
    writer.close()


def provisional_playback_figures(app, folder: str) -> dict:
    """Play a 720p clip while its landmarks are still being analysed: frames shown a
    second (each with its provisional preview, edited) and the share shown edited."""
    from app.window import MainWindow

    clip = os.path.join(folder, "long_720p.mp4")
    make_720p_long(clip)
    win = MainWindow(quiet=True, allow_gl=False)
    win.resize(1500, 950)
    win.show()
    wait(app, lambda: False, 0.5)
    s, p = win.session, win.project
    win.open_path(clip)
    wait(app, lambda: p.info is not None and p.analysed[:70].all(), 300)
    p.set_frame(5)
    wait(app, lambda: s.result is not None and s.result.t == 5, 30)
    dog = Watchdog()
    dog.start()
    t0 = time.perf_counter()
    win.toggle_play()
    wait(app, lambda: False, 2.0)  # the playhead stays behind the analysis (~frame 55)
    elapsed = time.perf_counter() - t0
    shown, edited = win.playback.shown, win.playback.edited_fraction
    win.toggle_play()
    # only frames already analysed were played (else those past it show unedited)
    still_analysing = s.analysis_worker is not None and p.analysed[: p.current_frame + 1].all()
    dog.timer.stop()
    win.close()
    return {
        "provisional_playback_fps": shown / elapsed,
        "provisional_playback_target_fps": float(p.info.fps) if p.info else float("nan"),
        "provisional_playback_edited_fraction": edited,
        "provisional_playback_still_analysing": still_analysing,
        "longest_gui_stall_during_provisional_playback_ms": 1e3 * dog.worst,
    }


def long_gop_figures(app, folder: str, fallback_720p: str, quick: bool) -> dict:
    """Open a long-GOP 720p clip in a fresh window and measure scrub, playback, export."""
    from app.window import MainWindow
    from app.workers.export import start_export
    from tssw.video import open_video
    from tssw.video.proxy import longest_gop

    clip = os.path.join(folder, "long_gop_720p.mp4")
    src = make_long_gop(clip, fallback_720p)
    os.environ["TSSW_PROXIES"] = os.path.join(folder, "proxies")  # made now, not reused
    with open_video(clip) as r:
        gop, info = longest_gop(r), r.info
    win = MainWindow(quiet=True, allow_gl=False)
    win.resize(1500, 950)
    win.show()
    s, p = win.session, win.project
    t0 = time.perf_counter()
    win.open_path(clip)
    wait(app, lambda: not s.opening, 300)
    wait(app, lambda: s.proxy_in_use, 600)
    proxy_s = time.perf_counter() - t0
    wait(app, lambda: s.analysis_worker is None, 900)
    wait(app, lambda: s.warp_worker is None, 900)
    scrub = _scrub(app, win, 10 if quick else 30)
    # Playback of a cached 2 s in/out range, looped twice.
    fps = float(info.fps)
    a = int(p.frame_count * 0.3)
    b = min(p.frame_count - 1, a + int(round(2 * fps)) - 1)
    p.set_frame(a)
    p.set_in_point(a)
    p.set_out_point(b)
    t0 = time.perf_counter()
    wait(app, lambda: win.timeline.cached_frames()[a : b + 1].all(), 900)
    cache_s = time.perf_counter() - t0
    dog = Watchdog()
    dog.start()
    win.toggle_play()
    wait(app, lambda: False, 2 * (b - a + 1) / fps)
    achieved, edited = win.playback.achieved_fps, win.playback.edited_fraction
    win.toggle_play()
    stall_play, own_play = dog.worst, dog.worst_own
    # Export of the whole clip in the background, the GUI thread watched meanwhile.
    p.set_in_point(0)
    p.set_out_point(p.frame_count - 1)
    dog.reset()
    t0 = time.perf_counter()
    job = start_export(win, os.path.join(folder, "long_gop_edited.mp4"), (0, p.frame_count))
    wait(app, lambda: job is None or job.ended, 1800)
    export_s = time.perf_counter() - t0
    stall_export, own_export = dog.worst, dog.worst_own
    dog.timer.stop()
    win.close()
    return {
        "long_gop_clip": f"{info.width}x{info.height}, {info.frame_count} frames, longest GOP "
        f"{gop} (from {os.path.basename(src)})",
        "long_gop_proxy_ready_s": proxy_s,
        "long_gop_scrub_ms_median": float(np.median(scrub)),
        "long_gop_scrub_ms_max": float(np.max(scrub)),
        "playback_cache_fill_s": cache_s,
        "playback_frames": b - a + 1,
        "playback_fps": achieved,
        "playback_target_fps": fps,
        "playback_edited_fraction": edited,
        "longest_gui_stall_during_playback_ms": 1e3 * stall_play,
        "longest_own_stall_during_playback_ms": 1e3 * own_play,
        "export_s": export_s,
        "export_ok": job is not None and job.result is not None,
        "longest_gui_stall_during_export_ms": 1e3 * stall_export,
        "longest_own_stall_during_export_ms": 1e3 * own_export,
        "load_average": os.getloadavg()[0],
    }


class Watchdog:
    """A 5 ms timer; the largest gap between ticks is the longest GUI-thread stall.

    ``worst_own`` only counts gaps during which this process itself kept a core at least
    half busy (its worker threads holding the GIL, or the GUI thread working): on a shared
    machine the others are mostly the OS running other processes instead of this one.
    """

    def __init__(self) -> None:
        from PySide6.QtCore import QTimer

        self.timer = QTimer(interval=5)
        self.timer.timeout.connect(self._tick)
        self.reset()

    def reset(self) -> None:
        self.last, self.last_cpu = time.perf_counter(), time.process_time()
        self.worst = self.worst_own = 0.0

    def start(self) -> None:
        self.reset()
        self.timer.start()

    def _tick(self) -> None:
        now, cpu = time.perf_counter(), time.process_time()
        gap = now - self.last
        self.worst = max(self.worst, gap)
        if cpu - self.last_cpu >= 0.5 * gap:
            self.worst_own = max(self.worst_own, gap)
        self.last, self.last_cpu = now, cpu


def wait(app, cond, timeout: float) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        app.processEvents()
        if cond():
            return True
        time.sleep(0.001)
    return False


def window_size_sweep(app, win) -> tuple[int, int]:
    """Resize ``win`` in 25 px steps; (most viewer resize events for one size, sizes)."""
    from app.views.resize_sweep import sweep

    sizes = [(w, h) for w in range(900, 1901, 25) for h in (600, 720, 950, 1050)]
    sizes += [(w, h) for h in range(600, 1051, 25) for w in (1280, 1500)]
    counts = sweep(app, win, win.viewer.viewport(), sizes, settle_s=0.01)
    return max(c for _, _, c in counts), len(sizes)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--no-long-gop", action="store_true",
                        help="skip the long-GOP clip (scrub, playback, export)")  # fmt: skip
    parser.add_argument("--only-long-gop", action="store_true",
                        help="only the long-GOP clip's figures")  # fmt: skip
    args = parser.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    # An empty landmark cache: the editor replays an analysis it finished before
    # (app.workers.analysis_cache), and the figures "during the analysis" need a real one.
    os.environ["TSSW_CACHE"] = tempfile.mkdtemp(prefix="tssw-bench-responsiveness-")
    from PySide6.QtWidgets import QApplication

    from app.window import MainWindow

    app = QApplication.instance() or QApplication(sys.argv[:1])
    folder = tempfile.mkdtemp(prefix="tssw-bench-")
    clip = os.path.join(folder, "sample_720p.mp4")
    make_720p(clip, 30 if args.quick else 75)
    if args.only_long_gop:
        from app.workers.detector import preload

        preload()
        _print_long_gop(long_gop_figures(app, folder, clip, args.quick))
        return 0
    from app.workers.detector import preload

    t_load = time.perf_counter()
    preload()  # what the window's session does at startup, before it is shown
    load_ms = 1e3 * (time.perf_counter() - t_load)
    win = MainWindow(quiet=True, allow_gl=False)
    win.resize(1500, 950)
    dog = Watchdog()
    dog.start()
    win.show()
    # The window paints itself once before the user can open anything: that first paint
    # (every dock laid out and drawn) is reported on its own, not as a stall of the open.
    wait(app, lambda: False, 0.5)
    first_paint = dog.worst
    dog.reset()
    s = win.session
    t_open = time.perf_counter()
    win.open_path(clip)  # opens on a worker: the loop keeps turning meanwhile
    wait(app, lambda: not s.opening, 300)
    open_ms = 1e3 * (time.perf_counter() - t_open)
    stall_opening = dog.worst
    wait(app, lambda: s.analysis_worker is None, 300)
    wait(app, lambda: s.warp_worker is None, 300)
    stall_open, own_open = dog.worst, dog.worst_own

    # Slider -> preview, at a frame well inside the clip.
    win.project.set_frame(20)
    wait(app, lambda: s.result is not None and s.result.t == 20, 30)
    n = 4 if args.quick else 12
    c_slider = win.mode_panel.controls["expression"]["c"]
    # The mode's strength changes the edited frame at any method; alpha only where the
    # method's warper uses it (TSSW), so at the default (per-frame MBA) nothing recomputes.
    first, full = _slider_moves(app, s, c_slider, [1.2 + 0.1 * (k % 2) + 0.02 * k
                                                   for k in range(n)])  # fmt: skip
    first_alpha, _ = _slider_moves(app, s, win.solver_panel.alpha,
                                   [0.5 + 0.25 * (k + 1) for k in range(n)])  # fmt: skip
    method = win.project.method

    # Scrub: random frames, time until shown.
    scrub = _scrub(app, win, 6 if args.quick else 20, seed=0)
    stall = dog.worst
    sweep_worst, sweep_sizes = window_size_sweep(app, win)
    t0 = time.perf_counter()
    win.close()
    close_ms = 1e3 * (time.perf_counter() - t0)
    figures = {
        "clip": "1280x720 H.264, made from the bundled sample",
        "slider_first_preview_ms_median": float(np.median(first)),
        "slider_full_preview_ms_median": float(np.median(full)),
        "alpha_slider_first_preview_ms_median": float(np.median(first_alpha)),
        "method": method,
        "scrub_frame_ms_median": float(np.median(scrub)),
        "scrub_frame_ms_max": float(np.max(scrub)),
        "longest_gui_stall_ms": 1e3 * stall,
        "close_ms": close_ms,
        "longest_gui_stall_during_open_and_analysis_ms": 1e3 * stall_open,
        "open_ms": open_ms,
        "longest_gui_stall_during_open_ms": 1e3 * stall_opening,
        "longest_own_stall_during_open_and_analysis_ms": 1e3 * own_open,
        "first_paint_ms": 1e3 * first_paint,
        "detector_load_at_startup_ms": load_ms,
        "window_sweep_max_viewer_resizes": sweep_worst,
    }
    print("TSSW Studio responsiveness at 720p (2 shared cores; medians)")
    from tssw.pipeline import method_spec

    per_frame = method_spec(method)[1] != "tssw"
    print(f"  slider -> first preview  {figures['slider_first_preview_ms_median']:7.1f} ms "
          f"(target 50; expression c, method {method}, fast stage: "
          f"{'fold guard of the frame alone' if per_frame else 'shorter warm-up'})")  # fmt: skip
    print(f"  slider -> exact preview  {figures['slider_full_preview_ms_median']:7.1f} ms "
          f"({'the export frame: fold guard coherent over +-0.25 s' if per_frame else f'{s.warmup} warm-up frames'})")  # fmt: skip
    print(f"  alpha slider -> preview  {figures['alpha_slider_first_preview_ms_median']:7.1f} ms "
          f"({'unused by the per-frame MBA: the frame on screen is the answer' if per_frame else 'TSSW'})")  # fmt: skip
    print(f"  scrub -> frame shown     {figures['scrub_frame_ms_median']:7.1f} ms "
          f"(max {figures['scrub_frame_ms_max']:.1f}; target 50)")  # fmt: skip
    print(
        f"  longest GUI stall        {figures['longest_gui_stall_ms']:7.1f} ms (target < 100; "
        f"{figures['longest_gui_stall_during_open_and_analysis_ms']:.1f} during open+analysis)"
    )
    print(f"  open+analysis stall      {1e3 * own_open:7.1f} ms with the editor's own threads "
          "busy (the rest: the OS ran other processes)")  # fmt: skip
    print(f"  first paint of the window{1e3 * first_paint:7.1f} ms (before anything is opened)")
    print(f"  opening the clip         {open_ms:7.1f} ms on a worker "
          f"(longest GUI stall meanwhile {1e3 * stall_opening:.1f} ms)")  # fmt: skip
    print(f"  detector load            {load_ms:7.1f} ms once at startup, before the window shows")
    print(f"  window-size sweep        {sweep_worst:7d} viewer resizes at worst over "
          f"{sweep_sizes} sizes (target <= 3)")  # fmt: skip
    print(f"  closing the window       {close_ms:7.1f} ms (stops the workers)")
    g = provisional_playback_figures(app, folder)
    figures.update(g)
    print(f"  playing while analysing  {g['provisional_playback_fps']:7.1f} fps of "
          f"{g['provisional_playback_target_fps']:.0f} (provisional previews, "
          f"{100 * g['provisional_playback_edited_fraction']:.0f}% edited; "
          f"{'analysis still running' if g['provisional_playback_still_analysing'] else 'PLAYHEAD PASSED THE ANALYSIS or it ended'}; "
          f"longest GUI stall {g['longest_gui_stall_during_provisional_playback_ms']:.1f} ms)")  # fmt: skip
    if args.no_long_gop:
        return 0
    g = long_gop_figures(app, folder, clip, args.quick)
    figures.update(g)
    _print_long_gop(g)
    return 0


def _print_long_gop(g: dict) -> None:
    print(f"Long-GOP 720p clip: {g['long_gop_clip']}")
    print(f"  scrub -> frame shown     {g['long_gop_scrub_ms_median']:7.1f} ms "
          f"(max {g['long_gop_scrub_ms_max']:.1f}; targets 50 / 150; all-intra proxy "
          f"in use {g['long_gop_proxy_ready_s']:.1f} s after opening)")  # fmt: skip
    print(f"  playback of a cached range {g['playback_fps']:5.1f} / "
          f"{g['playback_target_fps']:.1f} fps, {100 * g['playback_edited_fraction']:.0f}% "
          f"of frames edited ({g['playback_frames']} frames rendered ahead in "
          f"{g['playback_cache_fill_s']:.1f} s)")  # fmt: skip
    print(f"  longest GUI stall        {g['longest_gui_stall_during_playback_ms']:7.1f} ms "
          f"playing ({g['longest_own_stall_during_playback_ms']:.1f} with the editor's own "
          "threads busy; target < 100)")  # fmt: skip
    print(f"  longest GUI stall        {g['longest_gui_stall_during_export_ms']:7.1f} ms "
          f"exporting in the background ({g['longest_own_stall_during_export_ms']:.1f} with "
          f"the editor's own threads busy; {g['export_s']:.1f} s, "
          f"{'ok' if g['export_ok'] else 'FAILED'}; target < 100)")  # fmt: skip
    print(f"  (machine load average {g['load_average']:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    sys.exit(main())
