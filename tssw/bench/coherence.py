"""Temporal coherence on a ground-truth sequence: jitter, fidelity and leakage per method.

method.md item 2. The shipped real face (image and human 68-point annotation) moves in a
640x480 frame along a smooth trajectory (static head: mouth only; moving head: translation,
small rotation and scale too) while its mouth opens and closes. Detection is simulated as
``Q_t = Q*_t + N(0, sigma^2)``; the edit is expression exaggeration (lips and chin, c = 1.3,
relative to frame 0's closed mouth); the ideal is the same edit from the noise-free tracks,
warped by per-frame MBA. Frames are real images (the photo moved by the same motion), so
motion compensation measures the face's motion from the pixels as it does on a clip.

- jitter: RMS over frames and face pixels of (field_t - field_{t-1}) - (ideal_t - ideal_{t-1})
- fidelity: RMS of f_t(P_t) - z_t over the points; "undone" is ||f(P) - z|| / ||z|| over all
  points and frames (0 = edit fully achieved, 1 = nothing of it)
- leakage: largest |displacement| outside the face box grown by two lattice cells, from the
  full lattice surface for lattice methods (not the ROI-cropped field)
"""

from __future__ import annotations

import cv2
import numpy as np

from tssw.baselines.filters import OneEuroFilter, moving_average
from tssw.bench._scene import load_face
from tssw.warp import Warper

H, W = 480, 640
LIPS_CHIN = np.r_[5:12, 48:68]
DROP = [60, 64]  # the paper's 66 points


def trajectory(frames, moving):
    """Per-frame similarity (2x3) of the face and mouth opening (fraction of iod)."""
    t = np.arange(frames) / 25.0
    mouth = 0.12 * np.sin(np.pi * t / 1.2) ** 2
    if not moving:
        return [np.eye(2, 3) for _ in t], mouth
    mats = []
    for tt in t:
        ang = np.deg2rad(4 * np.sin(2 * np.pi * tt / 2.0))
        sc = 1 + 0.04 * np.sin(2 * np.pi * tt / 1.6)
        tx, ty = 25 * np.sin(2 * np.pi * tt / 2.4), 10 * np.sin(2 * np.pi * tt / 1.9)
        c, s = sc * np.cos(ang), sc * np.sin(ang)
        mats.append(np.array([[c, -s, tx], [s, c, ty]]))
    return mats, mouth


def sequence(frames, moving):
    """Frames, true tracks (T, 68, 2) and the neutral (frame 0) points."""
    img, pts = load_face()
    scale = 0.5 * H / np.ptp(pts[:, 1])
    centre = pts.mean(0)
    base_m = np.array(
        [[scale, 0, W / 2 - scale * centre[0]], [0, scale, H / 2 - scale * centre[1]]]
    )
    base = cv2.warpAffine(img, base_m, (W, H), borderMode=cv2.BORDER_REFLECT)
    pts0 = pts @ base_m[:, :2].T + base_m[:, 2]
    iod = np.linalg.norm(pts0[45] - pts0[36])
    mats, mouth = trajectory(frames, moving)
    imgs, tracks = [], []
    for m, mo in zip(mats, mouth, strict=True):
        local = pts0.copy()
        lower = np.r_[5:12, 55:60, 64:68]  # chin, lower lip, lower inner lip drop
        local[lower, 1] += mo * iod
        local[[48, 54, 60, 64], 1] += 0.5 * mo * iod
        about = np.array([W / 2, H / 2])
        a = m[:, :2]
        tr = m[:, 2] + about - a @ about  # rotate/scale about the frame centre
        tracks.append(local @ a.T + tr)
        imgs.append(cv2.warpAffine(base, np.c_[a, tr], (W, H), borderMode=cv2.BORDER_REFLECT))
    return imgs, np.array(tracks), pts0


def expression_edit(tracks, neutral_tracks, c=1.3):
    """Scale lips' and chin's displacement from the neutral shape by ``c`` (pose-aligned)."""
    out = tracks.copy()
    for t in range(len(tracks)):
        m, _ = cv2.estimateAffinePartial2D(neutral_tracks[t][[36, 39, 42, 45, 27, 30, 33]],
                                           tracks[t][[36, 39, 42, 45, 27, 30, 33]])  # fmt: skip
        neutral = neutral_tracks[t] @ m[:, :2].T + m[:, 2]
        out[t, LIPS_CHIN] = neutral[LIPS_CHIN] + c * (tracks[t, LIPS_CHIN] - neutral[LIPS_CHIN])
    return out


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="short sequence, sigma 1 only")
    parser.add_argument("--frames", type=int, default=50)
    parser.add_argument("--sigmas", default="0,0.5,1,2")
    parser.add_argument("--betas", default="1,5,20", help="TSSW beta values to compare")
    parser.add_argument("--alpha", type=float, default=0.8)
    parser.add_argument("--level", type=int, default=6, help="finest lattice level")
    parser.add_argument("--methods", default=None, help="comma list (default: all)")


def run_method(name, imgs, q, p, face_masks, boxes, alpha, beta, level=6):
    """Fields of one method over the sequence -> (fields (T,2,H,W) on masks, stats)."""
    method, mc, filt = name, False, None
    if name.startswith("tssw"):
        method, mc = "tssw", name.endswith("+mc")
    if name.startswith("mba+"):
        method, filt = "mba", name.split("+")[1]
    if filt == "moving-average":
        q, p = moving_average(q, 5), moving_average(p, 5)
    elif filt == "one-euro":
        fq, fp = OneEuroFilter(25, 1.0, 0.05), OneEuroFilter(25, 1.0, 0.05)
        q, p = np.stack([fq(x) for x in q]), np.stack([fp(x) for x in p])
    warper = Warper(
        H, W, level=level, alpha=alpha, beta=beta, method=method, motion_compensation=mc
    )
    fields, fid, mag, leak = [], [], [], 0.0
    grid = warper.grid
    for t in range(len(imgs)):
        if mc:
            _, field = warper.warp(imgs[t], q[t], p[t])
        else:
            field = warper.field(q[t], p[t])
        fields.append(field[:, face_masks[t]])
        px, py = np.clip(np.round(p[t]).astype(int), 0, [W - 1, H - 1]).T
        z = q[t] - p[t]
        if warper.psi is not None:
            f_at = grid.evaluate(warper.psi, p[t])
            full = grid.surface(warper.psi)
        else:
            f_at = field[:, py, px].T
            full = field
        fid.append(np.sum((f_at - z) ** 2, axis=1))
        mag.append(np.linalg.norm(z, axis=1))
        x0, y0, x1, y1 = boxes[t]
        outside = np.ones((H, W), bool)
        outside[y0:y1, x0:x1] = False
        leak = max(leak, float(np.abs(full[:, outside]).max()))
    fid_all = np.concatenate(fid)
    mag_all = np.concatenate(mag)
    return np.array(fields), {
        "fidelity_px": float(np.sqrt(np.mean(fid_all))),
        "edit_px": float(np.mean(mag_all)),
        # the part of the edit left undone: ||f(P) - z|| / ||z|| over all points and frames
        "undone": float(np.sqrt(fid_all.sum() / np.sum(mag_all**2))),
        "leakage_px": leak,
    }


def jitter(fields, ideal):
    d = np.diff(fields, axis=0) - np.diff(ideal, axis=0)
    return float(np.sqrt(np.mean(d**2)))


def face_mask_and_box(points, cell):
    hull = cv2.convexHull(points.astype(np.float32)).astype(np.int32)
    mask = np.zeros((H, W), np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    x0, y0 = points.min(0) - 2 * cell
    x1, y1 = points.max(0) + 2 * cell
    box = (int(max(x0, 0)), int(max(y0, 0)), int(min(x1, W)), int(min(y1, H)))
    return mask.astype(bool), box


def run(args) -> dict:
    frames = 16 if args.quick else args.frames
    sigmas = [1.0] if args.quick else [float(s) for s in args.sigmas.split(",")]
    betas = [float(b) for b in args.betas.split(",")]
    methods = [f"tssw b={b:g}" for b in betas] + [f"tssw b={b:g}+mc" for b in betas]
    methods += ["mba", "mls-rigid", "mls-similarity", "tps", "mba+moving-average", "mba+one-euro"]
    methods = ["smooth", *methods]
    if args.quick:
        methods = ["smooth", "tssw b=5", "tssw b=5+mc", "mba", "mls-similarity", "mba+one-euro"]
    if args.methods:
        methods = args.methods.split(",")
    results = {"frames": frames, "alpha": args.alpha, "rows": []}
    rng = np.random.default_rng(0)
    cell = min(H, W) / 64
    for moving in (False, True):
        imgs, true, _ = sequence(frames, moving)
        neutral = np.repeat(true[:1], frames, 0)
        # the neutral shape follows the head: move frame 0's points with each frame's pose
        for t in range(frames):
            m, _ = cv2.estimateAffinePartial2D(
                true[0][[36, 39, 42, 45, 27]], true[t][[36, 39, 42, 45, 27]]
            )
            neutral[t] = true[0] @ m[:, :2].T + m[:, 2]
        ideal_p = expression_edit(true, neutral)
        masks_boxes = [face_mask_and_box(true[t], cell) for t in range(frames)]
        # jitter is measured over the union of the face hulls (one pixel set for all frames)
        union = np.any([mb[0] for mb in masks_boxes], axis=0)
        masks = [union] * frames
        boxes = [mb[1] for mb in masks_boxes]
        ideal_w = Warper(H, W, method="mba")
        ideal = np.array([ideal_w.field(np.delete(true[t], DROP, 0), np.delete(ideal_p[t], DROP, 0))[:, masks[t]]
                          for t in range(frames)])  # fmt: skip
        head = "moving" if moving else "static"
        print(f"\n{head} head, {frames} frames, expression c = 1.3, alpha = {args.alpha}, "
              f"level {args.level}")  # fmt: skip
        print(f"{'sigma':>5} {'method':>22} {'jitter px':>10} {'vs MBA':>7} {'fidelity px':>12} "
              f"{'undone':>7} {'leak px':>8}")  # fmt: skip
        for sigma in sigmas:
            q = true + rng.normal(0, sigma, true.shape)
            p = expression_edit(q, neutral)  # the mode sees only the noisy points
            q66, p66 = np.delete(q, DROP, 1), np.delete(p, DROP, 1)
            rows = {}
            for name in methods:
                if name == "smooth":  # the render's default: smoothed track, per-frame MBA
                    from tssw.temporal import smooth_points

                    qs, _ = smooth_points(q, 25.0)
                    ps = expression_edit(qs, neutral)
                    fields, st = run_method("mba", imgs, np.delete(qs, DROP, 1),
                                            np.delete(ps, DROP, 1), masks, boxes,
                                            args.alpha, 1.0, args.level)  # fmt: skip
                    st["jitter_px"] = jitter(fields, ideal)
                    rows[name] = st
                    continue
                beta = float(name.split("b=")[1].split("+")[0]) if name.startswith("tssw") else 1.0
                fields, st = run_method(
                    name, imgs, q66, p66, masks, boxes, args.alpha, beta, args.level
                )
                st["jitter_px"] = jitter(fields, ideal)
                rows[name] = st
            base = rows["mba"]["jitter_px"]
            for name, st in rows.items():
                st["jitter_ratio_vs_mba"] = (
                    base / st["jitter_px"] if st["jitter_px"] > 0 else float("inf")
                )
                print(f"{sigma:5.1f} {name:>22} {st['jitter_px']:10.4f} {st['jitter_ratio_vs_mba']:6.2f}x "
                      f"{st['fidelity_px']:12.3f} {100 * st['undone']:6.1f}% {st['leakage_px']:8.3f}")  # fmt: skip
                results["rows"].append({"head": head, "sigma": sigma, "method": name, **st})
    return results
