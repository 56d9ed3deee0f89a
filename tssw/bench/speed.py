"""Speed of the warp stage (solve, surfaces, bicubic remap) per method at 360p/720p/1080p."""

from __future__ import annotations

import os
import time

import cv2
import numpy as np

from tssw.bench._scene import face_frame, mouth_edit
from tssw.warp import METHODS, Warper

RESOLUTIONS = {"360p": (360, 640), "720p": (720, 1280), "1080p": (1080, 1920)}


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="few frames, for tests")
    parser.add_argument("--frames", type=int, default=60, help="frames per TSSW/MBA run")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--resolutions", default=",".join(RESOLUTIONS))


def full_frame_remap_ms(frame, repeats):
    """Median time of the floor: one full-frame cubic cv2.remap with precomputed maps."""
    h, w = frame.shape[:2]
    mx, my = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    mx += 0.3
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        cv2.remap(frame, mx, my, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def time_method(method, frame, pts, frames, rng):
    """Warp a jittered sequence; return per-stage medians in ms (first frame excluded)."""
    h, w = frame.shape[:2]
    warper = Warper(h, w, method=method)
    noise = 1.0 * h / 720  # 1 px of detector noise at 720p, scaled with the frame
    rows = []
    for t in range(frames + 1):
        q = pts + rng.normal(0, noise, pts.shape)
        p = mouth_edit(q, 0.06)
        q, p = np.delete(q, [60, 64], axis=0), np.delete(p, [60, 64], axis=0)  # paper's 66
        t0 = time.perf_counter()
        warper.warp(frame, q, p)
        total = 1e3 * (time.perf_counter() - t0)
        s = warper.stats
        if t > 0:  # frame 0 is MBA and warms caches
            rows.append([s["t_solve"], s["t_surface"], s["t_remap"], total, s["cg_iterations"]])
    med = np.median(np.array(rows), axis=0)
    return dict(zip(["solve_ms", "surface_ms", "remap_ms", "total_ms", "cg_iterations"],
                    med.tolist(), strict=True), roi=list(warper.stats["roi"]))  # fmt: skip


def run(args) -> dict:
    cv2.setNumThreads(1)  # the target is on one core
    rng = np.random.default_rng(0)
    frames = 8 if args.quick else args.frames
    methods = args.methods.split(",")
    results = {"threads": {"opencv": cv2.getNumThreads(),
                           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")},
               "rows": []}  # fmt: skip
    print("warp stage, 66 landmarks (68 iBUG incl. inner mouth), medians over frames; "
          "floor = one full-frame cubic cv2.remap with precomputed maps, same run")  # fmt: skip
    header = (f"{'res':>6} {'method':>15} {'solve':>7} {'surface':>8} {'remap':>7} "
              f"{'total ms':>9} {'fps':>7} {'x floor':>8} {'CG it':>6}")  # fmt: skip
    print(header)
    for name in args.resolutions.split(","):
        h, w = RESOLUTIONS[name]
        frame, pts = face_frame(h, w)
        floor = full_frame_remap_ms(frame, 5 if args.quick else 30)
        print(f"{name:>6} {'floor (remap)':>15} {'':>7} {'':>8} {floor:7.2f} {floor:9.2f} "
              f"{1e3 / floor:7.1f} {1.0:8.2f}")  # fmt: skip
        results["rows"].append({"resolution": name, "method": "floor", "total_ms": floor})
        for method in methods:
            n = frames if method in ("tssw", "mba") else max(2, frames // 10)
            r = time_method(method, frame, pts, n, rng)
            r.update(resolution=name, method=method, fps=1e3 / r["total_ms"],
                     ratio_to_floor=r["total_ms"] / floor, frames=n)  # fmt: skip
            results["rows"].append(r)
            print(f"{name:>6} {method:>15} {r['solve_ms']:7.2f} {r['surface_ms']:8.2f} "
                  f"{r['remap_ms']:7.2f} {r['total_ms']:9.2f} {r['fps']:7.1f} "
                  f"{r['ratio_to_floor']:8.2f} {r['cg_iterations']:6.0f}")  # fmt: skip
    return results
