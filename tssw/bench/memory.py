"""Peak memory (RSS) of a render at 1080p and 4K, each in its own process.

A clip of ``--frames`` frames is made from the bundled sample, scaled to the frame height
and centred on the frame (so the face is large, as in real footage), its landmarks are
cached, then ``tssw.pipeline.render`` (expression, the default method) runs in a fresh
Python process that reports its peak resident set (``ru_maxrss``) and the RSS after
frames 1, 10, 30 and the last. What held 1.6 GB at 4K and what changed: see
:mod:`tssw.video.buffers`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

SAMPLE = Path(__file__).resolve().parents[2] / "resources" / "sample" / "grid_bbaf2n.mpg"
SIZES = {"360p": (640, 360), "720p": (1280, 720), "1080p": (1920, 1080), "4k": (3840, 2160)}

_CHILD = r"""
import json, resource, sys
from tssw.pipeline import render
def rss():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
marks = {}
def progress(done, total):
    if done in (1, 10, 30) or done == total:
        marks[done] = round(rss(), 1)
stats = render(sys.argv[1], sys.argv[2], "expression", overwrite=True, progress=progress)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"peak_mb": round(peak, 1), "rss_mb": marks, "fps": stats["fps"]}))
"""


def add_arguments(parser) -> None:
    parser.add_argument("--sizes", default="1080p,4k", help=f"of {','.join(SIZES)}")
    parser.add_argument("--frames", type=int, default=60, help="frames per clip (60)")
    parser.add_argument("--quick", action="store_true", help="360p, 12 frames")


def make_clip(path, width: int, height: int, frames: int) -> Path:
    """The sample's first ``frames`` frames (looped) scaled to ``height``, centred."""
    import cv2
    import numpy as np

    from tssw.video import VideoWriter, open_video

    with open_video(SAMPLE) as r:
        src = [f for _, f in r.frames()]
    with VideoWriter(path, width, height, 25, crf=23, preset="ultrafast", overwrite=True) as w:
        for i in range(frames):
            f = src[i % len(src)]
            fw = min(width, round(height * f.shape[1] / f.shape[0]))
            big = cv2.resize(f, (fw, height), interpolation=cv2.INTER_LINEAR)
            canvas = np.zeros((height, width, 3), np.uint8)
            x0 = (width - fw) // 2
            canvas[:, x0 : x0 + fw] = big
            w.write(canvas)
    return Path(path)


def run(args) -> dict:
    """Measure each size in a child process and print the table."""
    from tssw.pipeline import clip_landmarks

    sizes = ["360p"] if args.quick else [s.strip() for s in args.sizes.split(",") if s.strip()]
    frames = 12 if args.quick else args.frames
    bad = [s for s in sizes if s not in SIZES]
    if bad:
        raise ValueError(f"unknown size {bad[0]!r}; use {', '.join(SIZES)}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, TSSW_CACHE=os.path.join(tmp, "cache"))
        os.environ["TSSW_CACHE"] = env["TSSW_CACHE"]
        for size in sizes:
            w, h = SIZES[size]
            clip = make_clip(Path(tmp) / f"{size}.mp4", w, h, frames)
            clip_landmarks(clip)  # cached: the child renders only
            out = Path(tmp) / f"{size}_out.mp4"
            res = subprocess.run(
                [sys.executable, "-c", _CHILD, str(clip), str(out)],
                capture_output=True, text=True, env=env, check=False,
            )  # fmt: skip
            if res.returncode != 0:
                raise RuntimeError(f"{size} render failed: {res.stderr.strip()[-300:]}")
            results[size] = json.loads(res.stdout.strip().splitlines()[-1])
            out.unlink()
    print(f"render peak RSS, expression, {frames} frames, landmarks cached (one process each)")
    print(f"{'size':>6} {'peak MB':>8} {'fps':>6}  RSS MB after frame 1 / 10 / 30 / last")
    for size, r in results.items():
        marks = " / ".join(f"{v:.0f}" for v in r["rss_mb"].values())
        print(f"{size:>6} {r['peak_mb']:8.0f} {r['fps']:6.2f}  {marks}")
    return {"frames": frames, "sizes": results}
