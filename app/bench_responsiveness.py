"""Measure the editor's responsiveness and print the figures.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m app.bench_responsiveness [--quick]

A 720p clip is made from the bundled sample (upscaled, written with the engine's H.264
writer), opened in the real window, analysed, then:

- slider-to-preview latency: alpha is changed, the time until the first preview stage and
  until the full warm-up preview reach the GUI thread;
- scrub latency: random frames are requested, the time until each is shown;
- the longest GUI-thread stall, from a 5 ms QTimer watchdog running throughout.

Targets (issue 5): preview within 50 ms at 720p, scrub within 50 ms, stall < 100 ms.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "resources/sample/grid_bbaf2n.mpg")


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


class Watchdog:
    """A 5 ms timer; the largest gap between ticks is the longest GUI-thread stall."""

    def __init__(self) -> None:
        from PySide6.QtCore import QTimer

        self.timer = QTimer(interval=5)
        self.timer.timeout.connect(self._tick)
        self.last = time.perf_counter()
        self.worst = 0.0

    def start(self) -> None:
        self.last = time.perf_counter()
        self.timer.start()

    def _tick(self) -> None:
        now = time.perf_counter()
        self.worst = max(self.worst, now - self.last)
        self.last = now


def wait(app, cond, timeout: float) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        app.processEvents()
        if cond():
            return True
        time.sleep(0.001)
    return False


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtWidgets import QApplication

    from app.window import MainWindow

    app = QApplication.instance() or QApplication(sys.argv[:1])
    folder = tempfile.mkdtemp(prefix="tssw-bench-")
    clip = os.path.join(folder, "sample_720p.mp4")
    make_720p(clip, 30 if args.quick else 75)
    from app.workers.detector import preload

    t_load = time.perf_counter()
    preload()  # what the window's session does at startup, before it is shown
    load_ms = 1e3 * (time.perf_counter() - t_load)
    win = MainWindow(quiet=True, allow_gl=False)
    win.resize(1500, 950)
    win.show()
    dog = Watchdog()
    dog.start()
    s = win.session
    t_open = time.perf_counter()
    win.open_path(clip)  # opens on a worker: the loop keeps turning meanwhile
    wait(app, lambda: not s.opening, 300)
    open_ms = 1e3 * (time.perf_counter() - t_open)
    stall_opening = dog.worst
    wait(app, lambda: s.analysis_worker is None, 300)
    wait(app, lambda: s.warp_worker is None, 300)
    stall_open = dog.worst

    # Slider -> preview, at a frame well inside the clip.
    win.project.set_frame(20)
    wait(app, lambda: s.result is not None and s.result.t == 20, 30)
    first, full = [], []
    n = 4 if args.quick else 12
    for k in range(n):
        win.solver_panel.alpha.setValue(0.5 + 0.25 * (k + 1))
        t0 = time.perf_counter()
        spec = s.spec()
        wait(app, lambda spec=spec: s._last_answered is not None
             and s._last_answered.preview == spec, 10)  # fmt: skip
        first.append(1e3 * (time.perf_counter() - t0))
        wait(app, lambda: s.result.warmup >= s.warmup or s.result.reused_state, 10)
        full.append(1e3 * (time.perf_counter() - t0))
        wait(app, lambda: False, 0.05)  # let the user "pause" between moves
    warm = s.result.warmup

    # Scrub: random frames, time until shown.
    rng = np.random.default_rng(0)
    scrub = []
    shown = {}
    s.frame_shown.connect(lambda t, *_: shown.__setitem__("t", t))
    for t in rng.integers(0, win.project.frame_count, 6 if args.quick else 20):
        t = int(t)
        if t == win.project.current_frame:
            continue
        shown.clear()
        t0 = time.perf_counter()
        win.project.set_frame(t)
        wait(app, lambda t=t: shown.get("t") == t, 10)
        scrub.append(1e3 * (time.perf_counter() - t0))
    stall = dog.worst
    t0 = time.perf_counter()
    win.close()
    close_ms = 1e3 * (time.perf_counter() - t0)
    figures = {
        "clip": "1280x720 H.264, made from the bundled sample",
        "slider_first_preview_ms_median": float(np.median(first)),
        "slider_full_preview_ms_median": float(np.median(full)),
        "full_warmup_frames": int(warm),
        "scrub_frame_ms_median": float(np.median(scrub)),
        "scrub_frame_ms_max": float(np.max(scrub)),
        "longest_gui_stall_ms": 1e3 * stall,
        "close_ms": close_ms,
        "longest_gui_stall_during_open_and_analysis_ms": 1e3 * stall_open,
        "open_ms": open_ms,
        "longest_gui_stall_during_open_ms": 1e3 * stall_opening,
        "detector_load_at_startup_ms": load_ms,
    }
    print("TSSW Studio responsiveness at 720p (2 shared cores; medians)")
    print(f"  slider -> first preview  {figures['slider_first_preview_ms_median']:7.1f} ms "
          "(target 50; fast stage, shorter warm-up)")  # fmt: skip
    print(f"  slider -> full preview   {figures['slider_full_preview_ms_median']:7.1f} ms "
          f"({warm} warm-up frames)")  # fmt: skip
    print(f"  scrub -> frame shown     {figures['scrub_frame_ms_median']:7.1f} ms "
          f"(max {figures['scrub_frame_ms_max']:.1f}; target 50)")  # fmt: skip
    print(
        f"  longest GUI stall        {figures['longest_gui_stall_ms']:7.1f} ms (target < 100; "
        f"{figures['longest_gui_stall_during_open_and_analysis_ms']:.1f} during open+analysis)"
    )
    print(f"  opening the clip         {open_ms:7.1f} ms on a worker "
          f"(longest GUI stall meanwhile {1e3 * stall_opening:.1f} ms)")  # fmt: skip
    print(f"  detector load            {load_ms:7.1f} ms once at startup, before the window shows")
    print(f"  closing the window       {close_ms:7.1f} ms (stops the workers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
