"""Video I/O speed: open (index) time, random-frame fetch and frame stepping, transcode fps.

The default clip, ``../shared/data/videos/liveportrait/s18.mp4`` (720p H.264, 282 frames,
one keyframe), is a development-only clip that is not shipped; without it (or with
``--quick``) the bundled MPEG-1 sample is used. ``--gop N`` also measures a copy of the clip
re-encoded with a keyframe every N frames, since fetch time grows with the distance to the
previous keyframe.
"""

from __future__ import annotations

import os
import pathlib
import random
import statistics
import tempfile
import time

from tssw.video import open_video
from tssw.video.probe import forget_index
from tssw.video.transcoder import transcode

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEV_CLIP = ROOT.parent / "shared" / "data" / "videos" / "liveportrait" / "s18.mp4"
SAMPLE = ROOT / "resources" / "sample" / "grid_bbaf2n.mpg"


def add_arguments(parser) -> None:
    """Options of ``tssw bench video``."""
    parser.add_argument("--clip", type=pathlib.Path, default=None, help="clip to measure")
    parser.add_argument("--fetches", type=int, default=40, help="random frames to fetch")
    parser.add_argument("--preset", default="veryfast", help="x264 preset for transcode")
    parser.add_argument("--gop", type=int, default=30, help="also test a copy with this GOP")
    parser.add_argument("--quick", action="store_true", help="short run on the bundled sample")


def _fetch_times(path, fetches: int, seed: int = 0) -> dict:
    """Median seconds of a random ``frame(i)`` (cache of 1: every fetch decodes) and of a step."""
    forget_index()
    t = time.perf_counter()
    reader = open_video(path, cache_size=1)
    open_s = time.perf_counter() - t
    with reader:
        n = reader.info.frame_count
        rng = random.Random(seed)
        rand = []
        for i in [rng.randrange(n) for _ in range(fetches)]:
            t = time.perf_counter()
            reader.frame(i)
            rand.append(time.perf_counter() - t)
        step = []
        start = rng.randrange(max(1, n - fetches))
        for i in range(start, min(n, start + fetches)):
            t = time.perf_counter()
            reader.frame(i)
            step.append(time.perf_counter() - t)
        keys = int(reader._index.keyframe.sum())
        info = reader.info
    return {
        "clip": str(path),
        "size": f"{info.width}x{info.height}",
        "frames": n,
        "keyframes": keys,
        "open_s": open_s,
        "random_fetch_median_ms": 1000 * statistics.median(rand),
        "random_fetch_max_ms": 1000 * max(rand),
        "step_fetch_median_ms": 1000 * statistics.median(step),
    }


def _transcode_fps(path, dst, preset: str, threaded: bool, decode_thread: bool) -> float:
    t = time.perf_counter()
    # dst is a scratch file, written again for every configuration
    res = transcode(
        path, dst, preset=preset, threaded=threaded, decode_thread=decode_thread, overwrite=True
    )
    return res["frames"] / (time.perf_counter() - t)


def run(args) -> dict:
    """Measure and print; return the figures as a dict."""
    clip = args.clip or (DEV_CLIP if DEV_CLIP.exists() and not args.quick else SAMPLE)
    fetches = min(args.fetches, 10) if args.quick else args.fetches
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    result = {"cpus": cpus, "note": "medians; machine may be shared", "fetch": []}
    result["fetch"].append(_fetch_times(clip, fetches))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.mp4")
        if args.gop and not args.quick:
            gop_clip = os.path.join(tmp, f"gop{args.gop}.mp4")
            _reencode_with_gop(clip, gop_clip, args.gop)
            entry = _fetch_times(gop_clip, fetches)
            entry["clip"] = f"{clip.name} re-encoded, keyframe every {args.gop}"
            result["fetch"].append(entry)
        modes = [("no threads", False, False), ("encode thread", True, False)]
        modes.append(("decode + encode threads", True, True))
        result["transcode"] = []
        for label, enc, dec in modes:
            fps = _transcode_fps(clip, out, args.preset, enc, dec)
            result["transcode"].append({"mode": label, "fps": fps, "preset": args.preset})
    _print(result)
    return result


def _reencode_with_gop(src, dst, gop: int) -> None:
    """Write ``src`` as H.264 with a keyframe every ``gop`` frames (x264 ``keyint``)."""
    import av

    with open_video(src) as r, av.open(dst, "w") as out:
        s = out.add_stream("libx264", rate=r.info.fps)
        s.width, s.height, s.pix_fmt = r.info.width, r.info.height, "yuv420p"
        s.options = {"preset": "veryfast", "x264-params": f"keyint={gop}:min-keyint={gop}"}
        for i, img in r.frames():
            f = av.VideoFrame.from_ndarray(img, format="bgr24")
            f.pts = i
            for p in s.encode(f):
                out.mux(p)
        for p in s.encode(None):
            out.mux(p)


def _print(result: dict) -> None:
    print(f"video I/O ({result['cpus']} cpus, {result['note']})")
    print(f"{'clip':<44} {'size':>9} {'frames':>6} {'keys':>4} {'open s':>7} "
          f"{'random ms':>9} {'max ms':>7} {'step ms':>7}")  # fmt: skip
    for e in result["fetch"]:
        name = pathlib.Path(e["clip"]).name if "/" in e["clip"] else e["clip"]
        print(
            f"{name[:44]:<44} {e['size']:>9} {e['frames']:>6} {e['keyframes']:>4} "
            f"{e['open_s']:>7.2f} {e['random_fetch_median_ms']:>9.1f} "
            f"{e['random_fetch_max_ms']:>7.1f} {e['step_fetch_median_ms']:>7.1f}"
        )
    print(f"\n{'transcode mode':<26} {'fps':>7}  preset")
    for t in result["transcode"]:
        print(f"{t['mode']:<26} {t['fps']:>7.1f}  {t['preset']}")
