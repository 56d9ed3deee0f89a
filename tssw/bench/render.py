"""End-to-end render speed per mode (360p, 720p) and flicker of TSSW against per-frame MBA.

Speed: frames per second of ``tssw.pipeline.render`` (decode, mode, warp, composite,
H.264 encode at preset veryfast), with the clip's landmarks already cached (tracking is
timed apart and printed too). Flicker: the mean absolute frame-to-frame change of the output
minus that of the input, inside the face region (hull of the jaw and forehead), in 8-bit
grey levels; the lower the better, 0 means the edit adds no temporal change at all.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

DATA = Path("/work/shared/data/videos")
SAMPLE = Path(__file__).resolve().parents[2] / "resources" / "sample" / "grid_bbaf2n.mpg"
CLIPS = {
    "360p": (SAMPLE, DATA / "grid" / "sbia1a.mpg"),
    "720p": (DATA / "liveportrait" / "s18.mp4", DATA / "liveportrait" / "s32.mp4"),
}
TEMPLATE_CLIP = DATA / "grid" / "lbbc2a.mpg"


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="360p only, 25 frames")
    parser.add_argument("--frames", type=int, default=120, help="frames per clip (120)")


def _template(folder: Path) -> Path:
    """A template photo: a frame of another GRID speaker (CC BY 4.0)."""
    from tssw.video import open_video

    src = TEMPLATE_CLIP if TEMPLATE_CLIP.is_file() else SAMPLE
    with open_video(src) as r:
        frame = r.frame(24)
    path = folder / "template.png"
    cv2.imwrite(str(path), frame)
    return path


class _FlickerMeter:
    """Writer stand-in: accumulates output and input frame-to-frame change in the face."""

    def __init__(self, input_path, seq, a, b):
        from tssw.video import open_video

        self.reader = open_video(str(input_path))
        self.inputs = self.reader.frames(a, b)
        self.seq, self.t = seq, a
        self.prev = None
        self.out_change, self.in_change = [], []

    def write(self, frame):
        from tssw.modes import blending

        _, inp = next(self.inputs)
        g_out = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY).astype(np.float32)
        g_in = cv2.cvtColor(inp, cv2.COLOR_BGR2GRAY).astype(np.float32)
        pts = self.seq.points[self.t]
        if self.prev is not None and np.isfinite(pts).all():
            fh = self.seq.forehead[self.t]
            mask = blending.face_mask(g_in.shape, pts, fh if np.isfinite(fh).all() else None) > 0
            self.out_change.append(np.abs(g_out - self.prev[0])[mask].mean())
            self.in_change.append(np.abs(g_in - self.prev[1])[mask].mean())
        self.prev = (g_out, g_in)
        self.t += 1

    def close(self):
        self.inputs.close()
        self.reader.close()


def flicker(input_path, mode_name, params, method, n) -> float:
    """Added flicker (grey levels) of one mode and method over the first n frames."""
    from tssw.modes import make_mode
    from tssw.pipeline import FrameRenderer, _loop, clip_landmarks, prepare_clip
    from tssw.video import open_video

    seq = clip_landmarks(input_path)
    with open_video(str(input_path)) as reader:
        info = reader.info
        b = min(n, info.frame_count)
        clip, _ = prepare_clip(seq, (info.height, info.width), float(info.fps), method)
        mode = make_mode(mode_name, **params)
        mode.prepare(clip)
        meter = _FlickerMeter(input_path, seq, 0, b)
        try:
            _loop(reader, meter, FrameRenderer(clip, mode, method, 0.8, 1.0), 0, b, None, None)
        finally:
            meter.close()
    return float(np.mean(meter.out_change) - np.mean(meter.in_change))


def run(args) -> dict:
    from tssw.pipeline import clip_landmarks, render

    n = 25 if args.quick else args.frames
    sizes = ["360p"] if args.quick else ["360p", "720p"]
    results: dict = {"frames": n, "speed": {}, "flicker": {}, "landmarks_fps": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        template = _template(tmp)
        for size in sizes:
            clip, source = CLIPS[size]
            if not clip.is_file():
                print(f"{size}: {clip} missing, skipped")
                continue
            t0 = time.perf_counter()
            seq = clip_landmarks(clip, use_cache=False)
            results["landmarks_fps"][size] = len(seq) / (time.perf_counter() - t0)
            clip_landmarks(clip)  # fill the cache for the timed renders
            if source.is_file():
                clip_landmarks(source)
            modes = {
                "expression": {"c": 1.3},
                "beauty": {"strength": 1.0, "sex": "M" if size == "360p" else "F"},
                "makeup": {"template": str(template)},
                "replacement": {"source": str(source)},
            }
            results["speed"][size] = {}
            for name, params in modes.items():
                b = min(n, len(seq))
                stats = render(clip, tmp / f"{size}_{name}.mp4", name, params,
                               frame_range=(0, b))  # fmt: skip
                results["speed"][size][name] = stats
            results["flicker"][size] = {
                m: {meth: flicker(clip, m, modes[m], meth, n) for meth in ("tssw", "mba")}
                for m in ("expression", "beauty")
            }
    _print(results)
    return results


def _print(r: dict) -> None:
    target = {"expression": 30, "beauty": 30, "makeup": 10, "replacement": 10}
    print(f"End-to-end render speed (fps, {r['frames']} frames, landmarks cached; "
          "shared 2-core machine)")  # fmt: skip
    print(f"{'mode':12s}" + "".join(f"{s:>10s}" for s in r["speed"]) + "   720p target")
    for mode in target:
        row = "".join(f"{r['speed'][s][mode]['fps']:10.1f}" for s in r["speed"])
        print(f"{mode:12s}{row}   >= {target[mode]}")
    for s, fps in r["landmarks_fps"].items():
        print(f"landmark tracking {s}: {fps:.1f} fps (once per clip, cached)")
    print("\nAdded flicker in the face region (grey levels; lower is better)")
    print(f"{'clip':6s} {'mode':12s} {'tssw':>8s} {'mba':>8s} {'mba/tssw':>9s}")
    for s, modes in r["flicker"].items():
        for m, v in modes.items():
            ratio = v["mba"] / v["tssw"] if v["tssw"] > 1e-6 else float("inf")
            print(f"{s:6s} {m:12s} {v['tssw']:8.3f} {v['mba']:8.3f} {ratio:9.2f}")
