"""``tssw batch INPUTS... -o OUTDIR``: render many clips with one look, locally or on Dask.

(``tssw render --preset FILE`` takes the same look options; see :mod:`tssw.cli._look`.)
The module is named after ``render`` so that the command modules load in the order they
did before it existed (``bench`` first; the Ctrl-C-at-start test relies on that).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from tssw.cli._look import add_look_arguments, look_from_args


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch",
        help="render many clips with one preset (local process pool or a Dask cluster)",
        description="Render every clip of INPUTS (files, folders, globs, or CSV/JSON job "
        "lists whose columns override the look per clip: input, output, mode, range, track, "
        "landmarks, preset, method, alpha, beta, crf and mode parameters such as c) into "
        "OUTDIR. Existing outputs are skipped unless --overwrite, so a stopped batch resumes. "
        "A failing clip is recorded with its reason while the others go on; the summary is "
        "also written to OUTDIR/batch-report.json. With --scheduler (or TSSW_DASK_SCHEDULER) "
        "each clip is one task on an existing Dask cluster: its workers need tssw-studio "
        "installed and the paths reachable under the same names.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="clip, folder, glob or job list")
    p.add_argument("-o", "--outdir", required=True, help="output folder (created)")
    add_look_arguments(p)
    p.add_argument("--range", dest="frame_range", help="frames A:B of every clip")
    p.add_argument("--crf", type=int, default=18, help="x264 quality (18)")
    p.add_argument("--name", default="{stem}_{mode}.mp4",
                   help="output name template: {stem} {mode} {name} {index} {parent} "
                   "({stem}_{mode}.mp4)")  # fmt: skip
    p.add_argument(
        "-y", "--overwrite", action="store_true", help="render clips whose output exists"
    )
    p.add_argument(
        "--split",
        action="store_true",
        help="split long clips at shot cuts into chunks rendered in parallel and "
        "joined without re-encoding (clips of at least 2 x --min-chunk frames)",
    )
    p.add_argument("--min-chunk", type=int, default=250, help="shortest chunk in frames (250)")
    p.add_argument("--workers", type=int, help="local worker processes (one per core)")
    p.add_argument("--scheduler", help="Dask scheduler tcp://HOST:PORT (or TSSW_DASK_SCHEDULER)")
    p.set_defaults(func=run)


class _Display:
    """One overall line (redrawn on a terminal) and one line per finished clip."""

    def __init__(self, jobs, stream=None):
        self.jobs = {j.index: j for j in jobs}
        self.stream = stream or sys.stderr
        self.frames: dict[int, tuple[int, int]] = {}
        self.finished = 0
        self.start = time.perf_counter()
        self.last = 0.0
        self.tty = self.stream.isatty()

    def __call__(self, event) -> None:
        kind, i, a, b = event
        if kind == "frames":
            self.frames[i] = (a, b)
        elif kind == "end":
            self.finished += 1
            self.frames.pop(i, None)
            self._clip_line(i, a)
        self._overall(force=kind == "end")

    def close(self) -> None:
        """End the overall line (on a terminal)."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

    def _clip_line(self, i, e) -> None:
        name = os.path.basename(self.jobs[i].input)
        if e["status"] == "done":
            text = (f"done     {name} -> {os.path.basename(e['output'])}: {e['frames']} frames "
                    f"({e['faces']} edited), {e['fps']:.1f} fps")  # fmt: skip
        else:
            text = f"{e['status']:<8} {name}: {e['reason']}"
        self.stream.write(("\r\033[K" if self.tty else "") + text + "\n")

    def _overall(self, force=False) -> None:
        now = time.perf_counter()
        if not self.tty or (now - self.last < 0.2 and not force):
            return
        self.last = now
        n = len(self.jobs)
        part = sum(d / t for d, t in self.frames.values() if t)
        frac = (self.finished + part) / max(n, 1)
        bar = "#" * int(frac * 30) + "." * (30 - int(frac * 30))
        running = ", ".join(f"{os.path.basename(self.jobs[i].input)} {d}/{t}"
                            for i, (d, t) in list(self.frames.items())[:3])  # fmt: skip
        self.stream.write(f"\r\033[Kbatch [{bar}] {self.finished}/{n} clips "
                          f"{now - self.start:6.1f}s  {running}")  # fmt: skip
        self.stream.flush()


def run(args) -> int:
    from tssw import batch

    look = look_from_args(args)
    jobs = batch.plan(args.inputs, args.outdir, look, template=args.name,
                      frame_range=args.frame_range, crf=args.crf)  # fmt: skip
    executor = batch.executor_for(args.workers, args.scheduler)
    print(f"{len(jobs)} clip(s) on {executor.name}", file=sys.stderr)
    cancel = threading.Event()
    signals: list[int] = []

    def stop(signum, frame):
        if cancel.is_set():  # a second Ctrl-C aborts at once
            raise KeyboardInterrupt
        signals.append(signum)
        cancel.set()
        print("\nstopping: the running clips are cancelled, nothing half-written is kept "
              "(Ctrl-C again to abort)", file=sys.stderr)  # fmt: skip

    old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        display = _Display(jobs)
        with executor:
            report = batch.run_batch(jobs, args.outdir, executor, overwrite=args.overwrite,
                                     on_event=display, cancel=cancel,
                                     split=executor.slots() if args.split else None,
                                     min_chunk=args.min_chunk)  # fmt: skip
        display.close()
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    s = report["summary"]
    print(f"{s['done']} done, {s['skipped']} skipped, {s['failed']} failed, "
          f"{s['cancelled']} cancelled in {report['seconds']:.1f}s; report: "
          f"{os.path.join(os.path.abspath(args.outdir), batch.REPORT_NAME)}")  # fmt: skip
    if signals and signals[0] == signal.SIGTERM:
        return 143  # as every tssw command stopped by SIGTERM
    if cancel.is_set() or s["cancelled"]:
        return 130
    return 1 if s["failed"] else 0
