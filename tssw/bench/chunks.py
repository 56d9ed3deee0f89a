"""Long clip split at shot cuts: one piece vs chunks on 2 workers (speed, frames, seams).

The clip is 4,800 frames (64 shots) cut from the shared GRID clips in turn, 360x288 at
25 fps with their audio, encoded once and kept in ``~/.cache/tssw/bench``. Its landmarks
are tracked once before timing (cached, like a rerun). "One piece" is
:func:`tssw.pipeline.render` of the whole clip in this process; "split" is
:func:`tssw.batch.run_batch` with ``split`` on a warm process pool (the clip prepared once
in the parent, the chunks, the join included). The two run in turn ``--repeats`` times;
each run's times and the medians are printed, with the speed-up of the medians. The shot
cuts come from the landmarks (the tracker's); the search a clip without them would need is
timed apart. Then the two outputs are compared: frame count, every frame's timestamp, the
audio packets, and at each join the change the render adds between neighbouring frames
(output minus input mean absolute difference) against the same figure everywhere else
(target: no larger). Each run also prints the CPU seconds of every thread (/proc sampled,
:class:`ThreadCPU`) of the one-piece render and of each chunk worker, and the summary the
bound they set: one piece using ``c`` cores, a split doing the same CPU work on ``n`` cores
is at most ``n / c`` times faster (less CPU raises that bound in proportion).
``--profile`` then prints a cProfile of one chunk.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

GRID = Path("/work/shared/data/videos/grid")
SHOT = 75  # frames of one GRID clip
RATE = 44100


def add_arguments(parser) -> None:
    parser.add_argument("--frames", type=int, default=4800, help="clip length (4800)")
    parser.add_argument("--workers", type=int, default=2, help="pool workers (2)")
    parser.add_argument("--min-chunk", type=int, default=250, help="shortest chunk (250)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (3)")
    parser.add_argument("--profile", action="store_true",
                        help="then cProfile one chunk rendered in this process")  # fmt: skip


def _shot_audio(path) -> np.ndarray:
    import av

    resampler = av.AudioResampler(format="s16", layout="stereo", rate=RATE)
    parts = []
    with av.open(str(path)) as c:
        for frame in c.decode(c.streams.audio[0]):
            for f in resampler.resample(frame):
                parts.append(f.to_ndarray().reshape(-1, 2))
    a = np.concatenate(parts) if parts else np.zeros((0, 2), np.int16)
    n = SHOT * RATE // 25
    return np.pad(a[:n], ((0, max(0, n - len(a))), (0, 0)))


def make_clip(path: Path, n_frames: int) -> Path:
    """Write the long clip (H.264 + AAC) from the GRID clips in turn."""
    import av

    from tssw.video import open_video

    clips = sorted(GRID.glob("*.mpg"))
    if not clips:
        raise FileNotFoundError(f"{GRID}: no GRID clips")
    tmp = path.with_name(path.name + ".part")
    with av.open(str(tmp), "w", format="mp4") as out:
        v = out.add_stream("libx264", rate=25)
        v.width, v.height, v.pix_fmt = 360, 288, "yuv420p"
        v.options = {"crf": "16", "preset": "ultrafast", "keyint": "25"}
        a = out.add_stream("aac", rate=RATE, layout="stereo")
        written, shot, samples = 0, 0, 0
        while written < n_frames:
            src = clips[shot % len(clips)]
            with open_video(str(src)) as r:
                for _, f in r.frames(0, min(SHOT, n_frames - written)):
                    frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(f[:288, :360]),
                                                       format="bgr24")  # fmt: skip
                    frame.pts = written
                    for p in v.encode(frame.reformat(format="yuv420p")):
                        out.mux(p)
                    written += 1
            audio = _shot_audio(src)
            for k in range(0, len(audio), 1024):
                af = av.AudioFrame.from_ndarray(audio[k : k + 1024].reshape(1, -1),
                                                format="s16", layout="stereo")  # fmt: skip
                af.sample_rate, af.pts, af.time_base = RATE, samples, Fraction(1, RATE)
                samples += af.samples
                for p in a.encode(af):
                    out.mux(p)
            shot += 1
        for s in (v, a):
            for p in s.encode(None):
                out.mux(p)
    os.replace(tmp, path)
    return path


def _compare(source, one, split, joins) -> dict:
    """Timestamps, audio and the render's added neighbour change of two outputs."""
    import av

    def frames(path):
        with av.open(str(path)) as c:
            for f in c.decode(c.streams.video[0]):
                yield float(f.pts * f.time_base), f.to_ndarray(format="bgr24").astype(np.int16)

    def audio(path):
        with av.open(str(path)) as c:
            h = hashlib.sha1()
            for p in c.demux(c.streams.audio[0]):
                if p.size:
                    h.update(bytes(p))
            return h.hexdigest()

    ts_one, ts_split, added, prev = [], [], [], None
    for (t1, _), (t2, f2), (_, f0) in zip(frames(one), frames(split), frames(source),
                                          strict=False):  # fmt: skip
        ts_one.append(t1)
        ts_split.append(t2)
        if prev is not None:
            out_change = np.abs(f2 - prev[0]).mean()
            in_change = np.abs(f0 - prev[1]).mean()
            added.append(abs(out_change - in_change))
        prev = (f2, f0)
    added = np.array(added)  # added[t - 1]: between frames t - 1 and t
    at_joins = np.array([added[j - 1] for j in joins])
    mask = np.ones(len(added), bool)
    mask[[j - 1 for j in joins]] = False
    return {
        "frames_one": len(ts_one), "frames_split": len(ts_split),
        "timestamps_equal": ts_one == ts_split, "audio_equal": audio(one) == audio(split),
        "added_at_joins": at_joins.tolist(), "added_elsewhere_max": float(added[mask].max()),
        "added_elsewhere_median": float(np.median(added[mask])),
    }  # fmt: skip


class ThreadCPU:
    """CPU seconds of every thread of processes ``pids`` while it runs (a context manager).

    Threads end with their render (the decode, encode and codec threads), so /proc is
    sampled every ``interval`` s and each thread keeps its last reading; ``per_process()``
    then gives, per pid, the CPU of its threads that used at least ``floor`` s, largest
    first (the process's own total, exited threads included, is :func:`cpu_seconds`').
    """

    def __init__(self, pids, interval: float = 0.2):
        self.pids, self.interval = list(pids), interval
        self.start_cpu: dict = {}
        self.last: dict = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="thread-cpu", daemon=True)

    def _read(self) -> dict:
        tick = os.sysconf("SC_CLK_TCK")
        out = {}
        for pid in self.pids:
            try:
                tids = os.listdir(f"/proc/{pid}/task")
            except OSError:
                continue
            for tid in tids:
                try:
                    with open(f"/proc/{pid}/task/{tid}/stat") as f:
                        v = f.read().rsplit(")", 1)[1].split()
                    out[(pid, int(tid))] = (int(v[11]) + int(v[12])) / tick
                except (OSError, IndexError, ValueError):
                    pass
        return out

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.last.update(self._read())

    def __enter__(self):
        self.start_cpu = self._read()
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.last.update(self._read())

    def per_process(self, floor: float = 0.05) -> dict:
        """``{pid: [CPU s of each thread, largest first]}`` (threads of at least ``floor``)."""
        out: dict = {pid: [] for pid in self.pids}
        for (pid, tid), c in self.last.items():
            used = c - self.start_cpu.get((pid, tid), 0.0)
            if used >= floor and tid != self._thread.native_id:
                out[pid].append(used)
        return {pid: sorted(v, reverse=True) for pid, v in out.items()}


def _threads_line(sampled: ThreadCPU, names) -> str:
    parts = []
    for pid, cpus in sampled.per_process().items():
        if cpus:
            parts.append(f"{names.get(pid, pid)}: {len(cpus)} threads, "
                         + " ".join(f"{c:.1f}" for c in cpus[:8])
                         + (" ..." if len(cpus) > 8 else ""))  # fmt: skip
    return "; ".join(parts)


def _profile_chunk(clip, look, piece, workdir, top: int = 18) -> None:
    """cProfile of one chunk rendered in this process, as a worker renders it."""
    import cProfile
    import dataclasses
    import pstats

    from tssw import batch
    from tssw.batch_split import _split

    class _Serial:  # the executor interface _split needs (cut search, if any, here)
        def map(self, fn, items):
            return [fn(*a) for a in items]

    job = batch.plan([str(clip)], workdir, look)[0]
    plan = _split(job, 2, 1, None, _Serial())
    sub = dataclasses.replace(job, frame_range=f"{piece[0]}:{piece[1]}", prepared=plan[4],
                              output=str(Path(workdir) / "profiled.mp4"))  # fmt: skip
    prof = cProfile.Profile()
    prof.enable()
    entry = batch.run_job(sub, overwrite=True)
    prof.disable()
    print(f"\ncProfile of chunk {piece} in one process ({entry['seconds']:.1f} s; the decode "
          "and encode threads are not profiled, their waits show as lock acquires):")  # fmt: skip
    pstats.Stats(prof).sort_stats("cumulative").print_stats(top)


def run(args) -> dict:
    from tssw import batch, presets
    from tssw.bench.batch import cpu_seconds, load, worker_pids
    from tssw.chunks import _cache_path, clip_cuts, plan_chunks
    from tssw.pipeline import cache_dir, clip_landmarks, render
    from tssw.video import open_video

    folder = cache_dir().parent / "bench"
    folder.mkdir(parents=True, exist_ok=True)
    clip = folder / f"grid_long_{args.frames}.mp4"
    if not clip.is_file():
        t0 = time.perf_counter()
        make_clip(clip, args.frames)
        print(f"made {clip} in {time.perf_counter() - t0:.1f} s", flush=True)
    t0 = time.perf_counter()
    seq = clip_landmarks(clip)
    print(f"landmarks (cached after the first run): {time.perf_counter() - t0:.1f} s; "
          f"{len(seq.cuts)} shot cuts in them; load {load()}", flush=True)  # fmt: skip
    with open_video(str(clip)) as r:
        cut_cache = _cache_path(clip, r.info)
    look = presets.from_dict({"format": "tssw-preset", "version": 1, "mode": "expression",
                              "params": {"c": 1.3}})  # fmt: skip
    t_one, t_split, cpu_one, cpu_split, entries = [], [], [], [], []
    with tempfile.TemporaryDirectory(prefix="tssw-bench-chunks-") as tmp:
        one = Path(tmp) / "one.mp4"
        jobs = batch.plan([str(clip)], Path(tmp) / "split", look)
        with batch.LocalPool(args.workers) as pool:
            pool.start()
            pids = worker_pids(pool)
            # one piece and split interleaved, so a shared machine's load drifts over both
            names = {p: f"worker {k + 1}" for k, p in enumerate(pids[:-1])}
            names[os.getpid()] = "parent"
            for rep in range(args.repeats):
                t0, c0 = time.perf_counter(), cpu_seconds([os.getpid()])
                with ThreadCPU([os.getpid()]) as threads_one:
                    render(clip, one, "expression", {"c": 1.3}, overwrite=True)
                t_one.append(time.perf_counter() - t0)
                cpu_one.append(cpu_seconds([os.getpid()]) - c0)
                cut_cache.unlink(missing_ok=True)  # a search, if the landmarks had no cuts
                t0, c0 = time.perf_counter(), cpu_seconds(pids)
                with ThreadCPU(pids) as threads_split:
                    report = batch.run_batch(jobs, Path(tmp) / "split", pool,
                                             split=args.workers, min_chunk=args.min_chunk,
                                             overwrite=True)  # fmt: skip
                t_split.append(time.perf_counter() - t0)
                cpu_split.append(cpu_seconds(pids) - c0)
                entry = report["clips"][0]
                if entry["status"] != "done":
                    raise RuntimeError(f"split render {entry['status']}: {entry['reason']}")
                entries.append(entry)
                print(f"  run {rep + 1}: one piece {t_one[-1]:.1f} s (CPU {cpu_one[-1]:.1f} s), "
                      f"split {t_split[-1]:.1f} s (CPU {cpu_split[-1]:.1f} s: clip prepared "
                      f"{entry['prepare_seconds']:.2f} s, chunks "
                      + ", ".join(f"{x:.1f}" for x in entry["chunk_seconds"])
                      + f" s, join {entry['join_seconds']:.2f} s): "
                      f"{t_one[-1] / t_split[-1]:.2f}x; load {load()}", flush=True)  # fmt: skip
                print(f"    CPU s per thread: one piece: {_threads_line(threads_one, {os.getpid(): 'parent'})}; "
                      f"split: {_threads_line(threads_split, names)}", flush=True)  # fmt: skip
            cut_cache.unlink(missing_ok=True)
            t0 = time.perf_counter()
            cuts = clip_cuts(clip, args.workers, None, pool.map)
            t_cuts = time.perf_counter() - t0
        pieces = plan_chunks(seq.cuts or cuts, 0, args.frames, args.workers, args.min_chunk)
        joins = [s for s, _ in pieces[1:]]
        cmp = _compare(clip, one, jobs[0].output, joins)
        if args.profile:
            _profile_chunk(clip, look, pieces[-1], Path(tmp) / "profile")
    m_one, m_split = float(np.median(t_one)), float(np.median(t_split))
    print(f"\n{args.frames}-frame clip, chunks {pieces}; shot cuts from the "
          f"{entries[-1]['cuts_from']} ({entries[-1]['cuts']} cuts); a search of the clip "
          f"(landmarks without cuts) finds {len(cuts)} in {t_cuts:.1f} s on {args.workers} "
          f"workers, not part of the split time here")  # fmt: skip
    print(f"median of {args.repeats} runs: one piece {m_one:.1f} s, split {m_split:.1f} s "
          f"on {args.workers} workers: speed-up {m_one / m_split:.2f}x (target >= 1.60x; "
          f"per run " + ", ".join(f"{a / b:.2f}x" for a, b in zip(t_one, t_split, strict=True))
          + f"); CPU {np.median(cpu_one):.1f} s vs {np.median(cpu_split):.1f} s, i.e. "
          f"{np.median(cpu_one) / m_one:.2f} vs {np.median(cpu_split) / m_split:.2f} cores "
          f"used; load {load()}")  # fmt: skip
    c_one, c_split = float(np.median(cpu_one)), float(np.median(cpu_split))
    cores = c_one / m_one
    print(f"bound: one piece used {cores:.2f} cores, so the same CPU work on {args.workers} "
          f"cores is at most {args.workers / cores:.2f}x faster; the split's CPU is "
          f"{c_split / c_one:.2f}x one piece's, so at most "
          f"{args.workers / cores * c_one / c_split:.2f}x (before the clip's preparation "
          f"and the join, which run alone)")  # fmt: skip
    print(f"frames {cmp['frames_one']} vs {cmp['frames_split']}; timestamps equal: "
          f"{cmp['timestamps_equal']}; audio packets equal: {cmp['audio_equal']}")  # fmt: skip
    print("added neighbour change (grey levels) at the joins: "
          + ", ".join(f"{v:.3f}" for v in cmp["added_at_joins"])
          + f"; elsewhere median {cmp['added_elsewhere_median']:.3f}, "
          f"max {cmp['added_elsewhere_max']:.3f} (target: joins <= max elsewhere)")  # fmt: skip
    return {"frames": args.frames, "cuts": cuts, "chunks": pieces, "seconds_one": t_one,
            "seconds_split": t_split, "median_one": m_one, "median_split": m_split,
            "seconds_cuts": t_cuts, "speedup": m_one / m_split, "cpu_one": cpu_one,
            "cpu_split": cpu_split, "split_entries": entries, **cmp}  # fmt: skip
