"""Temporal coherence with real detector noise: jitter and error of each method vs the ideal.

A still photo from this repository (``resources/faces``, ``resources/landmarks``; ``--image``
adds others) is animated in a 640x480 frame with a known similarity motion: **still** (a slow
sub-pixel drift, so the detector's answer varies as on a real clip), **moving** (35 px sway,
a small turn and zoom) and **fast turn** (12 degrees and 40 px within 8 frames, held, and
back). The product's own tracker finds the landmarks on every frame (real dlib noise); the
true landmarks are dlib's fit on the still photo moved by the known motion. Each method
renders the edit (beauty; a mouth-and-chin edit in face coordinates) from the tracked
landmarks, in memory (lossless); the ideal is per-frame MBA from the true landmarks.

- pixel jitter: RMS over the face of the frame-to-frame change of (output - ideal), grey levels
- pixel error: mean |output - ideal| over the face, grey levels
- field jitter / error: the same for the backward displacement field, px (RMS)
- face jitter: pixel jitter with each frame's difference taken back to the first frame's
  face coordinates by the true motion, so an edit that differs from the ideal but moves with
  the face is not counted as flicker (on a moving head the image-space jitter is mostly that)

The output is 8-bit like a video file, so where output and ideal differ by a fraction of a
grey level the rounding flips pixels by one level from frame to frame; ``--float`` renders
float32 frames to show how much of the jitter that is.

Methods: the render methods (``tssw.pipeline.METHODS``: smooth = the default, smooth-tssw,
tssw-follow, tssw, mba, mls-similarity) and the hand-made landmark filters before per-frame
MBA: a causal 5-frame moving average, One Euro, and offline Gaussian smoothing (sigma 2).
A last row, ``bias-floor``, is not a method but what no smoother of this track can go below:
per-frame MBA from the true landmarks plus the default track's *mean* error in face
coordinates (the fit's bias, carried by the true motion), so it has no temporal noise at all.
The second part counts, on the shared real clips (``--clips``), frames detected, bridged,
faded and lost and the **pops** (the edit switching between off and full within one frame).
"""

from __future__ import annotations

import pathlib

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter1d

from tssw.landmarks.layout import STABLE, mean_shape68
from tssw.landmarks.similarity import fit_similarity
from tssw.modes.base import GeometricMode

ROOT = pathlib.Path(__file__).resolve().parents[2]
IMAGES = [ROOT / "resources" / "faces" / "lfpw_image_0001.png",
          ROOT / "resources" / "landmarks" / "image_0002.png"]  # fmt: skip
SHARED_CLIPS = ROOT.parent / "shared" / "data" / "videos"
H, W = 480, 640
FILTERS = ("mba+moving-average", "mba+one-euro", "mba+gauss2")
METHODS = ("smooth", "smooth-tssw", "tssw-follow", "tssw", "mba", "mls-similarity") + FILTERS
FLOOR = "bias-floor"


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="one image, 40 frames, 4 methods")
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--image", action="append", default=[], help="another face photo")
    parser.add_argument("--methods", default=None, help="comma list (default: all)")
    parser.add_argument("--motions", default="still,moving,fast-turn",
                        help="comma list, or 'none' for the real clips only")  # fmt: skip
    parser.add_argument("--edits", default="beauty,mouth-chin")
    parser.add_argument("--float", action="store_true",
                        help="render float32 frames (no rounding to 8 bits) to see the "
                        "jitter that rounding adds")  # fmt: skip
    parser.add_argument("--clips", default=None,
                        help="folder of real clips for pops/edited counts (default: "
                        "../shared/data/videos when present; 'none' to skip)")  # fmt: skip


class MouthChinEdit(GeometricMode):
    """Lower the chin and widen the mouth by fixed amounts in face coordinates."""

    name = "mouth-chin"

    def targets(self, t, Q):
        ref = mean_shape68()
        src = ref[list(STABLE)]
        q = Q[list(STABLE)]
        m = fit_similarity(src, q)  # least squares: deterministic, like the modes
        delta = np.zeros((len(Q), 2))
        delta[5:12, 1] = 0.06  # chin down (units of the outer-eye-corner distance)
        delta[48:60, 0] = 0.05 * np.sign(ref[48:60, 0])  # mouth wider
        return Q + delta @ m[:, :2].T


def motion(kind: str, T: int, rng) -> list:
    """Per-frame (scale factor, angle rad, offset (2,)) of the face about its start."""
    sway = gaussian_filter1d(rng.normal(0, 1, (T, 2)), 4, axis=0)
    sway *= 0.5 / max(np.abs(sway).max(), 1e-9)
    out = []
    for t in range(T):
        if kind == "still":
            out.append((1.0, 0.0, sway[t]))
        elif kind == "moving":
            out.append((1 + 0.03 * np.sin(2 * np.pi * t / 72), 0.06 * np.sin(2 * np.pi * t / 56),
                        np.array([35 * np.sin(2 * np.pi * t / 64),
                                  12 * np.sin(2 * np.pi * t / 48)])))  # fmt: skip
        else:  # fast turn: 8-frame ramps at T/3 (out) and 2T/3 (back)
            a, b = T // 3, 2 * T // 3
            r = np.clip((t - a) / 8, 0, 1) - np.clip((t - b) / 8, 0, 1)
            r = 0.5 - 0.5 * np.cos(np.pi * r)
            out.append((1.0, np.deg2rad(12) * r, np.array([40 * r, 0.0]) + sway[t]))
    return out


def animate(image_path, kind, T, seed=5):
    """Frames (T, H, W, 3) and true landmarks (T, 68, 2) of a photo moved by ``kind``."""
    from tssw.landmarks.detector import DlibDetector

    img = cv2.imread(str(image_path))
    if img is None:
        raise FileNotFoundError(f"{image_path}: cannot read the image")
    det = DlibDetector()
    faces = det.detect(img)
    if not faces:
        raise ValueError(f"{image_path}: dlib finds no face")
    pts0 = max(faces, key=lambda f: np.ptp(f.points[:, 1])).points
    c0 = pts0.mean(0)
    s0 = 260.0 / np.ptp(pts0[:, 1])
    frames, truth = [], []
    for s, th, off in motion(kind, T, np.random.default_rng(seed)):
        R = s0 * s * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        centre = np.array([W / 2, H / 2 + 10]) + off
        A = np.hstack([R, (centre - R @ c0)[:, None]])
        frames.append(cv2.warpAffine(img, A, (W, H), flags=cv2.INTER_CUBIC,
                                     borderMode=cv2.BORDER_REFLECT))  # fmt: skip
        truth.append(pts0 @ A[:, :2].T + A[:, 2])
    return np.stack(frames), np.array(truth)


def track(frames):
    """The product's tracking of in-memory frames -> LandmarkSequence (forehead placed)."""
    from fractions import Fraction

    from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
    from tssw.landmarks.tracker import FaceTracker

    video = VideoIdentity("bench", W, H, len(frames), Fraction(25))
    results = list(FaceTracker(fps=25.0).track(iter(frames), total=len(frames)))
    seq = LandmarkSequence.from_results(video, results, {"tool": "bench temporal"})
    seq.refresh_forehead()
    return seq


def _with_points(seq, points):
    from copy import deepcopy

    out = deepcopy(seq)
    out.points = np.asarray(points, dtype=np.float64).copy()
    out.refresh_forehead()
    return out


def filtered(seq, kind):
    """The hand-made baselines: the track filtered before per-frame MBA."""
    from tssw.baselines.filters import OneEuroFilter, moving_average

    p = seq.points
    if kind == "mba+moving-average":
        q = moving_average(p, 5)
    elif kind == "mba+one-euro":
        f = OneEuroFilter(25, 1.0, 0.05)
        q = np.stack([f(x) for x in p])
    else:
        q = gaussian_filter1d(p, 2.0, axis=0, mode="nearest")
    return _with_points(seq, q)


def bias_only(seq, truth, fps=25.0):
    """The true points plus the default track's mean error in face coordinates, (T, 68, 2).

    The error of frame ``t`` is taken to the first frame by the linear part of the true
    similarity (``truth`` is one shape moved by a similarity per frame), averaged over the
    frames, and carried back, so the result has the fit's bias and no temporal noise.
    """
    from tssw.temporal import prepare_track

    S = prepare_track(seq, fps, smooth=True).points[:, :68]
    lin = [fit_similarity(truth[0], q)[:, :2] for q in truth]
    err = [np.linalg.solve(a, (s - q).T).T for a, s, q in zip(lin, S, truth, strict=True)]
    mean = np.nanmean(err, axis=0)
    return np.array([q + mean @ a.T for a, q in zip(lin, truth, strict=True)])


def render_all(frames, seq, edit, method):
    """Rendered frames (grey float32) and fields of one method."""
    from tssw.modes import make_mode
    from tssw.pipeline import FrameRenderer, prepare_clip

    pipe_method = "mba" if method in FILTERS else method
    if method in FILTERS:
        seq = filtered(seq, method)
    clip, _ = prepare_clip(seq, (H, W), 25.0, pipe_method)
    mode = MouthChinEdit() if edit == "mouth-chin" else make_mode("beauty", strength=1.0)
    mode.prepare(clip)
    r = FrameRenderer(clip, mode, pipe_method)
    grey, fields = [], []
    for t, fr in enumerate(frames):
        out, _ = r.render(t, fr)
        grey.append(cv2.cvtColor(out, cv2.COLOR_BGR2GRAY).astype(np.float32))
        f = r.last_field
        fields.append(np.zeros((2, H, W), np.float32) if f is None else f)
    return np.stack(grey), np.stack(fields)


def face_frame_jitter(grey, ideal_g, truth):
    """RMS frame-to-frame change of (output - ideal) in the first frame's face coordinates.

    Each frame's difference is resampled by the true motion into frame 0 (``truth`` is one
    shape moved by a similarity per frame), so an edit that differs from the ideal but moves
    with the face does not count, and flicker on the face does.
    """
    hull = cv2.convexHull(truth[0].astype(np.float32)).astype(np.int32)
    mask = np.zeros((H, W), np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    mask = cv2.erode(mask, np.ones((5, 5), np.uint8)).astype(bool)
    back = []
    for g, i, q in zip(grey, ideal_g, truth, strict=True):
        m = fit_similarity(truth[0], q)  # frame-0 coordinates -> frame t
        back.append(cv2.warpAffine(g - i, m, (W, H), flags=cv2.INTER_LINEAR
                                   | cv2.WARP_INVERSE_MAP)[mask])  # fmt: skip
    return float(np.sqrt(np.mean(np.diff(np.array(back), axis=0) ** 2)))


def scores(grey, fields, ideal_g, ideal_f, mask, truth):
    e = (grey - ideal_g)[:, mask]
    ef = (fields - ideal_f)[:, :, mask]
    return {
        "pixel_jitter": float(np.sqrt(np.mean(np.diff(e, axis=0) ** 2))),
        "face_jitter": face_frame_jitter(grey, ideal_g, truth),
        "pixel_error": float(np.mean(np.abs(e))),
        "field_jitter": float(np.sqrt(np.mean(np.sum(np.diff(ef, axis=0) ** 2, axis=1)))),
        "field_error": float(np.sqrt(np.mean(np.sum(ef**2, axis=1)))),
    }


def run(args) -> dict:
    T = 40 if args.quick else args.frames
    images = [IMAGES[0]] if args.quick else IMAGES + [pathlib.Path(p) for p in args.image]
    methods = args.methods.split(",") if args.methods else [*METHODS, FLOOR]
    if args.quick and not args.methods:
        methods = ["smooth", "tssw", "mba", "mba+gauss2", FLOOR]
    results: dict = {"frames": T, "rows": [], "clips": []}
    motions = [] if args.motions == "none" else args.motions.split(",")
    for kind in motions:
        for edit in args.edits.split(","):
            acc: dict = {m: [] for m in methods}
            for image in images:
                frames, truth = animate(image, kind, T)
                seq = track(frames)
                if args.float:
                    frames = frames.astype(np.float32)
                ideal_seq = _with_points(seq, truth)
                ideal_g, ideal_f = render_all(frames, ideal_seq, edit, "mba")
                hull = cv2.convexHull(np.vstack(truth).astype(np.float32)).astype(np.int32)
                mask = np.zeros((H, W), np.uint8)
                cv2.fillConvexPoly(mask, hull, 1)
                mask = mask.astype(bool)
                for m in methods:
                    if m == FLOOR:
                        g, f = render_all(frames, _with_points(seq, bias_only(seq, truth)),
                                          edit, "mba")  # fmt: skip
                    else:
                        g, f = render_all(frames, seq, edit, m)
                    acc[m].append(scores(g, f, ideal_g, ideal_f, mask, truth))
            base = (
                {k: np.mean([s[k] for s in acc["mba"]]) for k in acc["mba"][0]}
                if "mba" in acc
                else None
            )
            print(f"\n{kind}, {edit} edit, {T} frames, {len(images)} image(s) (mean over images)")
            print(f"{'method':>20} {'px jitter':>9} {'vs MBA':>7} {'px err':>7} {'vs MBA':>7} "
                  f"{'field jit':>9} {'vs MBA':>7} {'field err':>9} {'face jit':>8} {'vs MBA':>7}")  # fmt: skip
            for m in methods:
                s = {k: float(np.mean([x[k] for x in acc[m]])) for k in acc[m][0]}
                row = {"motion": kind, "edit": edit, "method": m, **s}
                if base is not None:
                    row["jitter_ratio_vs_mba"] = base["pixel_jitter"] / max(
                        s["pixel_jitter"], 1e-12
                    )
                    row["error_ratio_vs_mba"] = s["pixel_error"] / max(base["pixel_error"], 1e-12)
                    row["field_jitter_ratio_vs_mba"] = base["field_jitter"] / max(
                        s["field_jitter"], 1e-12
                    )
                results["rows"].append(row)
                r1 = f"{row.get('jitter_ratio_vs_mba', np.nan):6.2f}x"
                r2 = f"{row.get('error_ratio_vs_mba', np.nan):6.2f}x"
                r3 = f"{row.get('field_jitter_ratio_vs_mba', np.nan):6.2f}x"
                r4 = base["face_jitter"] / max(s["face_jitter"], 1e-12) if base else np.nan
                print(f"{m:>20} {s['pixel_jitter']:9.3f} {r1} {s['pixel_error']:7.3f} {r2} "
                      f"{s['field_jitter']:9.4f} {r3} {s['field_error']:9.3f} "
                      f"{s['face_jitter']:8.3f} {r4:6.2f}x")  # fmt: skip
    results["clips"] = clip_counts(args)
    return results


def clip_counts(args) -> list:
    """Frames detected/bridged/faded/lost and pops per shared real clip (tracked, cached)."""
    folder = args.clips
    if folder == "none" or args.quick:
        return []
    folder = pathlib.Path(folder) if folder else SHARED_CLIPS
    if not folder.is_dir():
        print(f"\n{folder}: no real clips, skipped")
        return []
    from tssw.pipeline import clip_landmarks, prepare_clip
    from tssw.video import open_video

    rows = []
    print(f"\nreal clips ({folder}): frames, detected, bridged, faded, lost; pops default/raw")
    for path in sorted(folder.rglob("*")):
        if path.suffix.lower() not in (".mp4", ".mpg", ".mov", ".avi", ".mkv"):
            continue
        with open_video(str(path)) as reader:
            info = reader.info
        seq = clip_landmarks(path)
        row = {"clip": str(path.relative_to(folder))}
        for m in ("smooth", "tssw"):
            clip, rep = prepare_clip(seq, (info.height, info.width), float(info.fps), m)
            w = np.where(clip.has_face(), clip.weight, 0.0)
            row[m] = {**rep, "pops": count_pops(w, getattr(seq, "cuts", None) or [])}
        rows.append(row)
        d, r = row["smooth"], row["tssw"]
        print(f"{row['clip']:>28} {d['frames']:5d} {d['detected']:5d} {d['bridged']:4d} "
              f"{d['faded']:4d} {d['lost']:5d}   pops {d['pops']}/{r['pops']}")  # fmt: skip
    return rows


def count_pops(weight, cuts=()) -> int:
    """Frames where the edit strength jumps by more than half within one frame (not at a cut)."""
    w = np.asarray(weight, dtype=float)
    jumps = np.flatnonzero(np.abs(np.diff(w)) > 0.5) + 1
    return int(sum(1 for j in jumps if j not in set(cuts)))
