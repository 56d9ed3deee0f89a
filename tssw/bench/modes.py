"""Every editing mode on real clips: speed, added flicker, fold margin, makeup colour shift.

For each mode (expression, beauty, shape, makeup, replacement), on the 720p development
clip (``liveportrait/s18.mp4``; the replacement source ``s32.mp4``; the makeup template an
LFPW photo from ``/work/shared/data/landmarks``):

- **fps**: frames per second of the edit itself (targets, warp, composite; decoding and
  encoding excluded, they are ``tssw bench render``'s), median per-frame time;
- **flicker**: added flicker in the face region (mean absolute frame-to-frame grey-level
  change of the output minus the input's) with the render's default method, and with
  per-frame MBA on the raw track; their ratio (MBA / default, higher is better);
- **min det**: the smallest Jacobian determinant of the warp field over the edited
  region (the whole warped area for the geometric modes, the face for the transfers)
  over all frames; the guard rails promise > 0.2;
- **makeup colour shift**: mean CIELAB chroma change (delta a, b) on the skin outside the
  lips, eye shadow and cheeks (should be small, bounded) and inside them (the transfer);
- **replacement sharpness**: variance of the Laplacian of the pasted source face (before
  tone matching and blending, inside the seam mask) over that of the source frame's own
  face, median over frames; for the mode's single bicubic resampling from the source frame
  and for the old two-step path (affine alignment, then the warper's remap) on the same
  field. 1 means as sharp as the source (the faces' sizes differ a little).

It also writes a before/after strip per mode (``resources/docs/mode_<name>.png``; frame 37
of the bundled GRID sample, CC BY 4.0, the makeup template the same LFPW photo), small
enough to ship, and prints the guard's and the template check's notes.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

DATA = Path("/work/shared/data")
ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "grid_bbaf2n.mpg"
DOCS = ROOT / "resources" / "docs"
CLIP_720 = DATA / "videos" / "liveportrait" / "s18.mp4"
SOURCE_720 = DATA / "videos" / "liveportrait" / "s32.mp4"
SOURCE_360 = DATA / "videos" / "grid" / "lwbsza.mpg"
TEMPLATE = DATA / "landmarks" / "lfpw" / "image_0005.png"
TEMPLATE_SHIPPED = ROOT / "resources" / "faces" / "lfpw_image_0001.png"
STRIP_FRAME = 37

SHAPE = {"eyes": 0.5, "jaw": -0.6, "chin": 0.3, "smile": 0.4, "nose_width": -0.4}


def add_arguments(parser) -> None:
    parser.add_argument("--frames", type=int, default=60, help="720p frames per mode (60)")
    parser.add_argument("--quick", action="store_true", help="20 frames")
    parser.add_argument("--no-strips", action="store_true", help="do not write the PNGs")


def _params(mode: str, source, template) -> dict:
    return {
        "expression": {"c": 1.8},
        "beauty": {"strength": 1.0, "sex": "any"},
        "shape": dict(SHAPE),
        "makeup": {"template": str(template)},
        "replacement": {"source": str(source)},
    }[mode]


def _build(mode_name, params, seq_src=None, src_path=None):
    from tssw.modes import make_mode

    mode = make_mode(mode_name, **params)
    if mode_name == "replacement":
        mode.attach_landmarks(src_path, seq_src)
    return mode


class _Run:
    """One mode over frames a..b of a clip with one render method, measuring as it goes."""

    def __init__(self, path, mode_name, params, method, a, b, src_seq=None):
        from tssw.modes import warp_rows
        from tssw.pipeline import clip_landmarks, method_spec, prepare_clip
        from tssw.video import open_video
        from tssw.warp import Warper

        self.warp_rows = warp_rows
        seq = clip_landmarks(path)
        self.reader = open_video(str(path))
        info = self.reader.info
        self.size = (info.height, info.width)
        self.clip, _ = prepare_clip(seq, self.size, float(info.fps), method)
        self.raw = seq
        self.mode = _build(mode_name, params, src_seq, params.get("source"))
        self.mode.prepare(self.clip)
        _, wmethod, motion = method_spec(method)
        self.warper = Warper(*self.size, method=wmethod, motion_compensation=motion)
        self.a, self.b = a, min(b, info.frame_count)
        self.geometric = mode_name in ("expression", "beauty", "shape")

    def frames(self):
        """Yield (t, input, output, field or None, seconds) for every frame."""
        from tssw.modes import blending  # noqa: F401  (the modes' own import)

        has = self.clip.has_face()
        fresh = True
        for t, frame in self.reader.frames(self.a, self.b):
            if not has[t]:
                self.warper.reset()
                fresh = True
                yield t, frame, frame, None, 0.0
                continue
            if fresh:
                self.warper.reset()
                fresh = False
            t0 = time.perf_counter()
            Q = self.clip.control_points(t)
            P = self.mode.targets(t, Q)
            image, S = self.mode.source_image(t, frame)
            field = None
            warped = image
            if getattr(self.mode, "warps", True):
                r = self.warp_rows(len(P))
                warped, field = self.warper.warp(image, S[r], P[r])
            self.last_warped = warped
            out = self.mode.composite(t, frame, warped, Q, P)
            yield t, frame, out, field, time.perf_counter() - t0

    def close(self):
        self.reader.close()
        getattr(self.mode, "close", lambda: None)()


def _face(run, t):
    from tssw.modes import blending

    pts = run.raw.points[t]
    if not np.isfinite(pts).all():
        return None
    fh = run.raw.forehead[t]
    return blending.face_mask(run.size, pts, fh if np.isfinite(fh).all() else None) > 0


def _lap_var(image: np.ndarray, mask: np.ndarray) -> float:
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    return float(cv2.Laplacian(grey, cv2.CV_32F, ksize=3)[mask > 0].var())


def _sharpness(run, t, field, twice: bool) -> float:
    """Laplacian variance of the pasted face (the mode's resampling, or the old two-step
    one) over the source frame's own face's (replacement; frame ``t``)."""
    from tssw.modes import blending

    mode = run.mode
    Q = run.clip.control_points(t)
    mask = cv2.erode(mode.seam_mask(run.size, Q), np.ones((5, 5), np.uint8))
    box = blending.box_of(mask)
    if box is None:
        return float("nan")
    x0, y0, x1, y1 = box
    src = mode._source_frame(int(mode.map[t]))
    if twice:
        H, W = run.size
        flipped = cv2.flip(src, 1) if mode.mirrored else src
        aligned = cv2.warpAffine(flipped, mode.align[t], (W, H), flags=cv2.INTER_CUBIC,
                                 borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
        gx, gy = np.meshgrid(np.arange(x0, x1, dtype=np.float32),
                             np.arange(y0, y1, dtype=np.float32))  # fmt: skip
        face = cv2.remap(aligned, gx + field[0, y0:y1, x0:x1], gy + field[1, y0:y1, x0:x1],
                         cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
    else:
        face = mode.resample(t, run.last_warped[y0:y1, x0:x1])
    seq = mode.source_seq
    s = int(mode.map[t])
    fh = seq.forehead[s] if seq.forehead is not None else None
    own = blending.face_mask(src.shape[:2], seq.points[s],
                             fh if fh is not None and np.isfinite(fh).all() else None,
                             shrink=mode.params.inset)  # fmt: skip
    own = cv2.erode(own, np.ones((5, 5), np.uint8))
    return _lap_var(face, mask[y0:y1, x0:x1]) / max(_lap_var(src, own), 1e-6)


def measure(path, mode_name, params, method, n, src_seq=None, colour=False) -> dict:
    """fps, flicker, min det (and for makeup the colour shift) of one mode and method."""
    from tssw.modes import blending, guard
    from tssw.modes.makeup import region_masks

    run = _Run(path, mode_name, params, method, 0, n, src_seq)
    times, d_out, d_in, dets = [], [], [], []
    shift_plain, shift_reg = [], []
    sharp_once, sharp_twice = [], []
    prev = None
    try:
        for t, inp, out, field, sec in run.frames():
            face = _face(run, t)
            g_out = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY).astype(np.float32)
            g_in = cv2.cvtColor(inp, cv2.COLOR_BGR2GRAY).astype(np.float32)
            if face is not None:
                times.append(sec)
                if prev is not None:
                    d_out.append(np.abs(g_out - prev[0])[face].mean())
                    d_in.append(np.abs(g_in - prev[1])[face].mean())
                if field is not None:
                    det = guard.jacobian_det(field)
                    moved = np.abs(field).max(axis=0) > 1e-3
                    where = moved if run.geometric else (face & moved)
                    if where.any():
                        dets.append(float(det[where].min()))
                if mode_name == "replacement" and field is not None:
                    sharp_once.append(_sharpness(run, t, field, twice=False))
                    sharp_twice.append(_sharpness(run, t, field, twice=True))
                if colour:
                    pts = run.raw.points[t]
                    regions = np.zeros(run.size, bool)
                    for m in region_masks(run.size, pts).values():
                        regions |= m > 0
                    near = cv2.dilate(regions.astype(np.uint8), np.ones((15, 15), np.uint8)) > 0
                    inner = blending.face_mask(run.size, pts, shrink=0.06) > 0
                    dab = np.linalg.norm(
                        blending.to_lab(out)[..., 1:] - blending.to_lab(inp)[..., 1:], axis=2
                    )
                    shift_plain.append(float(dab[inner & ~near].mean()))
                    shift_reg.append(float(dab[regions].mean()))
            prev = (g_out, g_in)
    finally:
        run.close()
    res = {
        "fps": float(1.0 / np.median(times)) if times else 0.0,
        "flicker": float(np.mean(d_out) - np.mean(d_in)) if d_out else 0.0,
        "min_det": float(min(dets)) if dets else None,
        "report": getattr(run.mode, "report", dict)(),
    }
    if sharp_once:
        res["sharpness"] = float(np.median(sharp_once))
        res["sharpness_twice"] = float(np.median(sharp_twice))
    if colour:
        res["skin_shift"] = float(np.mean(shift_plain))
        res["region_shift"] = float(np.mean(shift_reg))
    return res


def _thumb(image: np.ndarray, height: int) -> np.ndarray:
    s = height / image.shape[0]
    return cv2.resize(
        image, (max(int(image.shape[1] * s), 1), height), interpolation=cv2.INTER_AREA
    )


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1,
                cv2.LINE_AA)  # fmt: skip
    return out


def strip(mode_name, params, src_seq=None, t=STRIP_FRAME) -> np.ndarray:
    """Before | after crop of the face of frame ``t`` of the bundled sample (uint8 BGR),
    led by the template photo (makeup) or the source's frame (replacement)."""
    run = _Run(SAMPLE, mode_name, params, "smooth", max(t - 12, 0), t + 1, src_seq)
    try:
        for k, inp, out, _, _ in run.frames():
            if k == t:
                pts = run.raw.points[t]
                x0, y0 = (pts.min(axis=0) - (45, 75)).astype(int)
                x1, y1 = (pts.max(axis=0) + (45, 25)).astype(int)
                x0, y0 = max(x0, 0), max(y0, 0)
                pair = [_label(inp[y0:y1, x0:x1], "before"),
                        _label(out[y0:y1, x0:x1], f"{mode_name}")]  # fmt: skip
                h = pair[0].shape[0]
                if mode_name == "makeup":
                    photo = cv2.imread(str(params["template"]))
                    pair.insert(0, _label(_thumb(photo, h), "template"))
                if mode_name == "replacement":
                    from tssw.video import open_video

                    with open_video(str(params["source"])) as r:
                        src = r.frame(int(run.mode.map[t]))
                    sp = src_seq.points[int(run.mode.map[t])]
                    sx0, sy0 = np.maximum((sp.min(axis=0) - (45, 75)).astype(int), 0)
                    sx1, sy1 = (sp.max(axis=0) + (45, 25)).astype(int)
                    pair.insert(0, _label(_thumb(src[sy0:sy1, sx0:sx1], h), "source"))
                return np.hstack(pair)
    finally:
        run.close()
    raise RuntimeError(f"frame {t} not reached")


def run(args) -> dict:
    from tssw.pipeline import clip_landmarks

    n = 20 if args.quick else int(args.frames)
    have_720 = CLIP_720.is_file() and SOURCE_720.is_file()
    template = TEMPLATE if TEMPLATE.is_file() else TEMPLATE_SHIPPED
    path = CLIP_720 if have_720 else SAMPLE
    source = SOURCE_720 if have_720 else SAMPLE
    src_seq = clip_landmarks(source)
    out: dict = {"clip": str(path), "frames": n, "template": str(template), "modes": {}}
    for name in ("expression", "beauty", "shape", "makeup", "replacement"):
        params = _params(name, source, template)
        seq = src_seq if name == "replacement" else None
        main = measure(path, name, params, "smooth", n, seq, colour=name == "makeup")
        mba = measure(path, name, params, "mba", n, seq)
        main["flicker_mba"] = mba["flicker"]
        main["flicker_ratio"] = mba["flicker"] / main["flicker"] if main["flicker"] > 0 else None
        main["min_det_mba"] = mba["min_det"]
        out["modes"][name] = main
        _print_row(name, main)
    if not args.no_strips:
        src360 = SOURCE_360 if SOURCE_360.is_file() else SAMPLE
        seq360 = clip_landmarks(src360)
        for name in ("expression", "beauty", "shape", "makeup", "replacement"):
            params = _params(name, src360, template)
            img = strip(name, params, seq360 if name == "replacement" else None)
            target = DOCS / f"mode_{name}.png"
            cv2.imwrite(str(target), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
            out.setdefault("strips", []).append(str(target))
        print("strips written to " + ", ".join(Path(p).name for p in out["strips"]))
    print("\nnotes")
    for name, r in out["modes"].items():
        rep = r["report"]
        for key in ("guard_note", "retime_note"):
            if rep.get(key):
                print(f"  {name}: {rep[key]}")
        for note in rep.get("template_notes", []):
            print(f"  {name}: {note}")
    return out


def _print_row(name, r):
    if name == "expression":
        print(f"Modes on {CLIP_720.name if CLIP_720.is_file() else SAMPLE.name} "
              "(fps: the edit alone, median; flicker: grey levels added in the face)")  # fmt: skip
        print(f"{'mode':12s}{'fps':>7s}{'flicker':>9s}{'mba':>8s}{'mba/x':>7s}"
              f"{'min det':>9s}{'(mba)':>7s}")  # fmt: skip
    ratio = f"{r['flicker_ratio']:7.1f}" if r["flicker_ratio"] else f"{'-':>7s}"
    det = f"{r['min_det']:9.2f}" if r["min_det"] is not None else f"{'-':>9s}"
    det_m = f"{r['min_det_mba']:7.2f}" if r["min_det_mba"] is not None else f"{'-':>7s}"
    print(f"{name:12s}{r['fps']:7.1f}{r['flicker']:9.3f}{r['flicker_mba']:8.3f}{ratio}{det}{det_m}")
    if "sharpness" in r:
        print(f"{'':12s}sharpness of the pasted face vs the source's (Laplacian variance): "
              f"{r['sharpness']:.2f} resampled once, {r['sharpness_twice']:.2f} twice")  # fmt: skip
    if "skin_shift" in r:
        print(f"{'':12s}makeup colour shift (delta ab): skin {r['skin_shift']:.2f}, "
              f"lips/eye shadow/cheeks {r['region_shift']:.2f}")  # fmt: skip
