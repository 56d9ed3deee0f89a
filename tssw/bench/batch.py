"""Batch speed: 8 shared GRID clips, expression preset, 1 vs 2 workers, process pool vs Dask.

Only one executor is alive at a time: each timed run starts its executor (the pool's
processes, or a Dask LocalCluster with its client), warms it with one untimed batch of two
clips per worker, times the batch and closes it, so the start-up and the warm-up are
excluded for both kinds alike and no idle cluster (its scheduler and nannies in this
process, its workers' heartbeats) takes CPU from another setting's run. Beside the pool
of 1 and of 2 workers, "1 core" is the pool of 1 worker held to one core (affinity, as
``taskset -c 0``; it then gives itself one thread per codec, as each of 2 workers does):
a lone worker's decode and encode run on threads of their own, so the plain pool of 1
already uses more than a core, and the table gives 2 workers against both. The settings run
in turn within each repeat (pool and Dask of the same worker count side by side, the order
reversed every other repeat) so a shared machine's drifting load falls on all of them
alike. The clips' landmarks are tracked once beforehand (cached, as a batch rerun finds
them) and that time is printed apart. A run is the wall time of
:func:`tssw.batch.run_batch` over all clips with ``overwrite``; the table gives the median
of ``--repeats`` runs, the speed-up over one pool worker, and the Dask LocalCluster against
the pool with the same number of workers (target: 2 workers >= 1.7x one, Dask within 10%
of the pool); each run prints its seconds, CPU (the parent's apart), the workers' minor
page faults and every clip's seconds in its worker.
"""

from __future__ import annotations

import os
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

GRID = Path("/work/shared/data/videos/grid")
#: The LocalCluster's settings, as a render farm would set its workers (printed with the
#: table). The workers' statistical profiler samples every thread each 10 ms: 10-15% more
#: CPU per clip here (4 GRID clips, 2 workers). The event-loop tick (a check that no
#: handler blocks the loop, every 20 ms in the scheduler, each nanny and each worker) made
#: an idle 2-worker cluster take 0.27 s CPU in this process and 0.29 s in its workers per
#: 10 s; at 1 s, 0.16 s and 0.14 s.
DASK_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s"}


def add_arguments(parser) -> None:
    parser.add_argument("--clips", type=int, default=8, help="clips from the GRID folder (8)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per setting (3)")
    parser.add_argument("--workers", default="1,2", help="worker counts (1,2)")
    parser.add_argument("--no-dask", action="store_true", help="the process pool only")


def cpu_seconds(pids) -> float:
    """User + system CPU seconds so far of processes ``pids`` (all their threads)."""
    return _stat_sum(pids, (11, 12)) / os.sysconf("SC_CLK_TCK")  # utime, stime


def minor_faults(pids) -> int:
    """Minor page faults so far of processes ``pids``."""
    return _stat_sum(pids, (7,))  # minflt


def _stat_sum(pids, columns) -> int:
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += sum(int(fields[c]) for c in columns)
        except (OSError, IndexError, ValueError):
            pass
    return total


def worker_pids(executor) -> list[int]:
    """Process ids of the executor's workers (this machine only) and of this process."""
    if hasattr(executor, "workers"):
        executor.start()
        pids = list(executor._pool._processes)  # every worker process of the pool
    else:
        pids = list(executor.scheduler.run(os.getpid).values())
    return sorted(set(pids)) + [os.getpid()]


def load() -> str:
    """The machine's load averages and CPU pressure (a shared machine)."""
    text = " ".join(open("/proc/loadavg").read().split()[:3])
    try:
        some = open("/proc/pressure/cpu").readline().split()[1]
        text += f", cpu pressure {some}"
    except (OSError, IndexError):
        pass
    return text


@contextmanager
def _executor(kind: str, n: int):
    """A started executor with ``n`` warm workers: the process pool or a Dask LocalCluster."""
    from tssw.batch import DaskExecutor, LocalPool, warm_up

    if kind in ("pool", "1 core"):
        every = os.sched_getaffinity(0)
        if kind == "1 core":  # the pool's workers inherit the parent's affinity at start
            os.sched_setaffinity(0, sorted(every)[:n])
        try:
            with LocalPool(n) as pool:
                pool.start()
                os.sched_setaffinity(0, every)  # the parent (the batch's loop) unpinned
                yield pool
        finally:
            os.sched_setaffinity(0, every)
        return
    import dask
    from distributed import Client, LocalCluster

    dask.config.set(DASK_CONFIG)
    # dashboard off; the scheduler's small HTTP server (health, metrics) on a free port
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                      ) as cluster, Client(cluster) as client:  # fmt: skip
        client.wait_for_workers(n)
        client.run(warm_up)
        yield DaskExecutor(client)


def _timed(s, ex, jobs, tmp, rep, pids, times, cpu, parent, per_clip, faults) -> None:
    """One batch on executor ``ex`` (setting ``s``); recorded unless ``rep`` < 0."""
    from tssw.batch import run_batch

    t0, c0 = time.perf_counter(), cpu_seconds(pids)
    p0, f0 = cpu_seconds([os.getpid()]), minor_faults(pids[:-1])
    report = run_batch(jobs, tmp, ex, overwrite=True)
    bad = [c for c in report["clips"] if c["status"] != "done"]
    if bad:
        raise RuntimeError(f"{bad[0]['input']}: {bad[0]['status']}: {bad[0]['reason']}")
    if rep < 0:
        return
    times[s].append(time.perf_counter() - t0)
    cpu[s].append(cpu_seconds(pids) - c0)
    parent[s].append(cpu_seconds([os.getpid()]) - p0)
    faults[s].append(minor_faults(pids[:-1]) - f0)
    clip_s = [c["seconds"] for c in report["clips"]]
    per_clip[s].append(clip_s)
    print(f"  run {rep + 1} {s[0]} x{s[1]}: {times[s][-1]:.2f} s, CPU {cpu[s][-1]:.1f} s "
          f"(parent {parent[s][-1]:.2f} s), {faults[s][-1]} page faults; per clip " + " ".join(f"{x:.2f}" for x in clip_s)
          + f" s (sum {sum(clip_s):.1f}); load {load()}", flush=True)  # fmt: skip


def run(args) -> dict:
    from tssw import presets
    from tssw.batch import plan
    from tssw.pipeline import clip_landmarks

    clips = sorted(GRID.glob("*.mpg"))[: args.clips]
    if len(clips) < args.clips:
        raise FileNotFoundError(f"{GRID}: needs {args.clips} .mpg clips, found {len(clips)}")
    counts = [int(w) for w in str(args.workers).split(",")]
    look = presets.from_dict(
        {"format": "tssw-preset", "version": 1, "mode": "expression", "params": {"c": 1.3}}
    )
    t0 = time.perf_counter()
    for c in clips:
        clip_landmarks(c)
    tracking = time.perf_counter() - t0
    from tssw.video import open_video

    frames = 0
    for c in clips:
        with open_video(str(c)) as r:
            frames += r.info.frame_count
    settings = [("pool", n) for n in counts]
    if 1 in counts and hasattr(os, "sched_setaffinity") and len(os.sched_getaffinity(0)) > 1:
        settings.append(("1 core", 1))  # one worker held to one core, as each of n workers
    if not args.no_dask:
        settings += [("dask", n) for n in counts]
    times: dict = {s: [] for s in settings}
    cpu: dict = {s: [] for s in settings}
    parent: dict = {s: [] for s in settings}  # CPU of this process (the batch's parent)
    per_clip: dict = {s: [] for s in settings}  # seconds of each clip in its worker
    faults: dict = {s: [] for s in settings}  # minor page faults of the workers
    order = sorted(settings, key=lambda s: (s[1], s[0] == "dask"))  # pool n, (1 core), dask n
    with tempfile.TemporaryDirectory(prefix="tssw-bench-batch-") as tmp:
        jobs = plan([str(c) for c in clips], tmp, look)
        # One executor alive at a time: an idle LocalCluster (its scheduler and nannies in
        # this process, its workers' heartbeats) took about 1 s of CPU per pool run here
        # when it was kept beside the pool, and two clusters kept side by side doubled
        # Dask's own overhead.
        for rep in range(args.repeats):
            for s in order if rep % 2 == 0 else order[::-1]:
                with _executor(*s) as ex:
                    pids = worker_pids(ex)
                    warm = jobs[: 2 * s[1]]  # untimed: every worker's first clips
                    _timed(s, ex, warm, tmp, -1, pids, times, cpu, parent, per_clip, faults)
                    _timed(s, ex, jobs, tmp, rep, pids, times, cpu, parent, per_clip, faults)
    rows = [{"executor": k, "workers": n, "seconds": t, "median": float(np.median(t)),
             "cpu_median": float(np.median(cpu[(k, n)])),
             "parent_cpu_median": float(np.median(parent[(k, n)])),
             "page_faults_median": float(np.median(faults[(k, n)])),
             "clip_seconds": per_clip[(k, n)],
             "clip_median": float(np.median(per_clip[(k, n)]))}
            for (k, n), t in times.items()]  # fmt: skip
    base = next(r["median"] for r in rows if r["executor"] == "pool" and r["workers"] == counts[0])
    print(f"\nbatch of {len(clips)} GRID clips ({frames} frames), expression c = 1.3, "
          f"median of {args.repeats} runs; landmarks tracked once before: {tracking:.1f} s")  # fmt: skip
    print(
        f"{'executor':>10} {'workers':>7} {'median s':>9} {'fps':>7} {'speed-up':>9} "
        f"{'vs pool':>8} {'CPU s':>7} {'parent':>7} {'clip s':>7} {'faults':>8}"
    )
    for r in rows:
        pool = next(p["median"] for p in rows if p["executor"] == "pool"
                    and p["workers"] == r["workers"])  # fmt: skip
        r["speedup"] = base / r["median"]
        r["vs_pool"] = r["median"] / pool
        print(f"{r['executor']:>10} {r['workers']:>7} {r['median']:9.2f} "
              f"{frames / r['median']:7.1f} {r['speedup']:8.2f}x {r['vs_pool']:7.2f}x "
              f"{r['cpu_median']:7.1f} {r['parent_cpu_median']:7.2f} "
              f"{r['clip_median']:7.2f} {r['page_faults_median']:8.0f}")  # fmt: skip
    for n in counts:  # the runs of a repeat are neighbours in time: their ratio is steadier
        if ("dask", n) in times:
            ratios = [d / p for d, p in zip(times[("dask", n)], times[("pool", n)], strict=True)]
            print(f"Dask / pool with {n} worker(s), run by run: "
                  + ", ".join(f"{x:.2f}x" for x in ratios)
                  + f" (median {np.median(ratios):.2f}x)")  # fmt: skip
    pools = {r["workers"]: r for r in rows if r["executor"] == "pool"}
    one_core = next((r for r in rows if r["executor"] == "1 core"), None)
    if one_core is not None and 1 in pools:
        lone = pools[1]["cpu_median"] / pools[1]["median"]
        for n in sorted(k for k in pools if k > 1):
            print(f"pool {n} workers vs 1: {pools[1]['median'] / pools[n]['median']:.2f}x "
                  f"(the lone worker used {lone:.2f} cores: its decode and encode run on "
                  f"threads of their own); vs 1 worker held to one core (the same threads "
                  f"as each of {n}): {one_core['median'] / pools[n]['median']:.2f}x")  # fmt: skip
    print("targets: 2 workers >= 1.70x one; Dask time within 10% of the pool (vs pool <= 1.10x); "
          "Dask config " + ", ".join(f"{k} = {v}" for k, v in DASK_CONFIG.items()))  # fmt: skip
    print(
        "CPU s: user + system time of the workers and this process per run, parent: of this "
        "process alone; clip s: median seconds of one clip in its worker (load, landmarks, "
        "render, encode), faults: the workers' minor page faults per run (median); "
        f"load now {load()}"
        " (the kernel shares the CPU per session: on a busy machine more workers cannot "
        "get more of it)"
    )
    return {"clips": [str(c) for c in clips], "frames": frames, "tracking_s": tracking,
            "rows": rows}  # fmt: skip
