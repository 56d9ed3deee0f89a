"""Makeup transfer from a template photo (paper Sec. 5.2, after Guo and Sim 2009).

The template is checked first (:mod:`tssw.modes.template`): the largest face is used (the
others are named in the notes), a turned face is mirrored from its visible half or
refused, and what is not skin (glasses, hair, hands) is masked out of the transfer.

Per frame: the template is moved onto the face by the affine fit of its outline, brows,
eye corners and nose to the frame's (``ALIGN_ROWS``; smoothed over the clip, so the
template does not jitter with the detector), then the warper takes its 68 (+ 7 forehead)
points onto the frame's, the skin mask riding along as the image's alpha; where reaching
them would fold the field over the face, the points near the fold give way
(:meth:`guard.FoldGuard.local_scale`). Both images are split into structure, skin-detail and colour
layers in CIELAB (:mod:`blending`); the frame's structure (its lighting) is always kept:

- detail: ``D = D_frame + detail * skin * m * (D_template - D_frame)`` (``m`` the
  template's skin mask); the eyes and the mouth's inside keep the frame's own detail;
- colour: the template's colour (over the frame's lightness, only where ``m``) is
  Poisson-blended into the face, which removes a global skin-tone mismatch at the face
  boundary but keeps local colour; the change ``d_ab`` is then weighted per region:
  ``lips``, ``eye_shadow`` (lid to brow) and ``cheeks`` take their weight of it, the rest of
  the skin takes ``skin_tone`` of it, bounded to ``SKIN_SHIFT_MAX`` Lab units, so a warm
  template cannot turn the cheeks orange; ``colour`` scales everything.

Without a template (``template=None``) the mode only smooths the skin:
``D = (1 - smooth * skin) * D_frame``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tssw.landmarks.similarity import smooth_transforms
from tssw.modes import blending, guard, pose
from tssw.modes.base import Clip, check_range
from tssw.modes.template import Template, prepare_template

#: Rows the template is aligned on (per frame, an affine): the stable points (eye corners,
#: nose), the jaw and the brows; the lips are left out (they move with speech).
ALIGN_ROWS = np.r_[pose.STABLE68, pose.JAW, pose.BROWS]
#: Bound of the skin-tone change (Lab a, b units) outside lips, eye shadow and cheeks.
SKIN_SHIFT_MAX = 6.0


@dataclass(frozen=True)
class MakeupParams:
    """Parameters of the makeup mode (weights in [0, 1]).

    template : path of the template photo, or None for skin smoothing only.
    detail : share of the template's skin detail (Guo and Sim use 1).
    colour : overall share of the template's colour.
    skin_tone : share of the template's skin tone on plain skin (outside lips, eye shadow
        and cheeks), whose change is also bounded to SKIN_SHIFT_MAX.
    lips, eye_shadow, cheeks : share of the template's colour in those regions.
    smooth : skin smoothing when there is no template.
    template_face : which face of the template photo, by decreasing size (None: the
        largest).
    """

    template: str | Path | None = None
    detail: float = 0.8
    colour: float = 0.6
    smooth: float = 0.7
    skin_tone: float = 0.3
    lips: float = 1.0
    eye_shadow: float = 1.0
    cheeks: float = 0.8
    template_face: int | None = None

    def __post_init__(self):
        for name in ("detail", "colour", "smooth", "skin_tone", "lips", "eye_shadow", "cheeks"):
            check_range(name, getattr(self, name), 0.0, 1.0)
        if self.template is not None and not Path(self.template).is_file():
            raise FileNotFoundError(f"template photo not found: {self.template}")


def load_template(path, detector=None, face_index=None) -> Template:
    """Read a template photo, find and check its face (:func:`template.prepare_template`).

    Raises LandmarkError when the photo holds no usable face, ValueError when it is not an
    image.
    """
    from tssw.landmarks import DlibDetector

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"template {path} is not an image OpenCV can read")
    faces = (detector or DlibDetector(upsample=1)).detect(image)
    return prepare_template(image, faces, face_index, name=Path(str(path)).name)


def _poly(shape_hw, pts) -> np.ndarray:
    mask = np.zeros(shape_hw, np.uint8)
    cv2.fillPoly(mask, [np.round(pts).astype(np.int32)], 255, lineType=cv2.LINE_AA)
    return mask


def region_masks(shape_hw, points68) -> dict[str, np.ndarray]:
    """uint8 masks (H, W) of the makeup regions: ``lips``, ``eye_shadow``, ``cheeks``.

    Eye shadow is the band between the upper lid and the brow (the eye itself left out);
    cheeks are ellipses on the cheekbones, below the eyes and beside the nose.
    """
    p = np.asarray(points68, dtype=np.float64)
    width = np.ptp(p[pose.JAW, 0])
    lids = np.zeros(shape_hw, np.uint8)
    for lid, brow, eye in (
        ([36, 37, 38, 39], [17, 18, 20, 21], pose.RIGHT_EYE),
        ([42, 43, 44, 45], [22, 23, 25, 26], pose.LEFT_EYE),
    ):
        # The lower 70% of the band from the upper lid to the brow (the brow stays).
        upper = 0.3 * p[lid] + 0.7 * p[brow]
        band = np.vstack([p[lid], upper[::-1]])
        lids |= cv2.subtract(_poly(shape_hw, band), _poly(shape_hw, p[eye]))
    cheeks = np.zeros(shape_hw, np.uint8)
    for eye, wing, jaw in ((pose.RIGHT_EYE, 31, 2), (pose.LEFT_EYE, 35, 14)):
        c = 0.4 * p[eye].mean(axis=0) + 0.3 * p[wing] + 0.3 * p[jaw]
        axes = (int(0.11 * width), int(0.08 * width))
        ang = float(np.degrees(np.arctan2(*(p[45] - p[36])[::-1])))
        cv2.ellipse(cheeks, (int(c[0]), int(c[1])), axes, ang, 0, 360, 255, -1, cv2.LINE_AA)
    return {"lips": blending.lips_mask(shape_hw, p), "eye_shadow": lids, "cheeks": cheeks}


class MakeupMode:
    """Transfer a template's skin detail and colour onto the face of every frame.

    ``notes`` (and ``report()``) say what the template check did: which face, mirroring,
    the share of the face masked as non-skin.
    """

    name = "makeup"

    def __init__(self, params: MakeupParams | None = None, template: Template | None = None):
        self.params = params or MakeupParams()
        if template is None and self.params.template is not None:
            template = load_template(self.params.template, face_index=self.params.template_face)
        self.tpl = template
        if template is None:
            self.template = self.template68 = None
            self.notes = []
        else:
            self.template, self.template68 = template.image, template.points
            self.notes = list(template.notes)
            # A grey photo has no colour to give: only its skin detail moves.
            chroma = template.image[..., :3].astype(np.int16)
            grey = np.abs(chroma - chroma.mean(axis=2, keepdims=True)).max() <= 6
            self.colour_scale = 0.0 if grey else 1.0
            if grey:
                self.notes.append("the template photo is greyscale: only its skin detail "
                                  "is transferred, no colour")  # fmt: skip
        # Skin smoothing alone moves nothing, so the pipeline skips the warp.
        self.warps = self.template is not None
        self.guard = guard.FoldGuard(face_only=True)

    def prepare(self, clip: Clip) -> None:
        self.clip = clip
        self.guard.reset(clip)
        if self.template is None:
            return
        from tssw.landmarks.forehead import place_forehead

        T = self.template68
        self.template_points = T if clip.forehead is None else np.vstack([T, place_forehead(T)])
        ok = self._has_face = clip.has_face()
        mats = np.tile(np.eye(2, 3), (clip.n_frames, 1, 1))
        for t in np.flatnonzero(ok):
            # An affine, not a similarity, fitted on the outline as well as the eyes and nose:
            # it takes up most of a turned head's foreshortening and a face shape unlike the
            # template's, so the non-rigid rest the warp must do (and could fold on) stays
            # small. On the shared 720p clip the unguarded field's determinant goes from
            # -0.5 (eyes and nose only) to +0.06, and the guard leaves the eyes and lips
            # closer to the frame's (median 2.9 px off, was 3.6).
            mats[t] = pose.fit_affine(T[ALIGN_ROWS], clip.points[t][ALIGN_ROWS])
        self.align = smooth_transforms(mats, ok)

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        # The template's points go where the frame's are: the frame's points are the
        # targets, unless reaching them would fold the warp (then part way, guard).
        P = np.array(Q, dtype=np.float64)
        if self.template is None:
            return P
        if self._guard_points(t) is None:
            return P
        return self.guard.transfer(t, self._guard_points, self.clip.n_frames, self.clip.fps)

    def _guard_points(self, u: int):
        """(aligned template points, frame points, composited outline) of frame ``u`` for
        the fold guard, or None without a face."""
        if not self._has_face[u]:
            return None
        P = np.array(self.clip.control_points(u), dtype=np.float64)
        return pose.apply(self.align[u], self.template_points), P, guard.transfer_region(P)

    def source_image(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The template (BGRA: alpha is its skin mask) moved onto frame ``t``'s face."""
        if self.template is None:
            return frame, self.clip.control_points(t)
        H, W = frame.shape[:2]
        A = self.align[t]
        aligned = cv2.warpAffine(
            self.template, A, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
        )
        return aligned, pose.apply(A, self.template_points)

    def composite(self, t, frame, warped, Q, P) -> np.ndarray:
        Q68 = np.asarray(Q[:68], dtype=np.float64)
        forehead = Q[68:75] if len(Q) >= 75 else None
        face = blending.face_mask(frame.shape[:2], Q68, forehead)
        box = blending.box_of(face, pad=8)
        if box is None:
            return frame
        x0, y0, x1, y1 = box
        crop = (slice(y0, y1), slice(x0, x1))
        local = Q68 - (x0, y0)
        face = face[crop]
        width = np.ptp(Q68[pose.JAW, 0])
        radius = max(int(round(width / 15)), 2)
        skin = cv2.subtract(face, blending.feature_mask(face.shape, local))
        skin_f = blending.feather(skin, radius)
        lab = blending.to_lab(frame[crop])
        S, D, ab = blending.decompose(lab, radius, fast=self.template is not None)
        if self.template is None:
            out = np.empty_like(lab)
            out[..., 0] = S + (1.0 - self.params.smooth * skin_f) * D
            out[..., 1:] = ab
            result = frame.copy()
            result[crop] = blending.from_lab(out)
            return result
        p = self.params
        wt = warped[crop]
        # Planes, not channels of (h, w, 3) arrays: arithmetic on contiguous float32
        # planes is 2-3x cheaper than on strided channel views.
        L, a, b = cv2.split(lab)
        # The template's skin mask (its alpha), softened: 0 where it showed no skin.
        m = blending.feather(wt[..., 3], 1.5) if wt.shape[2] == 4 else np.float32(1.0)
        tlab = blending.to_lab(np.ascontiguousarray(wt[..., :3]))
        _, Dt, _ = blending.decompose(tlab, radius, fast=True)
        _, at, bt = cv2.split(tlab)
        out_l = S + D + (p.detail * skin_f * m) * (Dt - D)
        regions = region_masks(face.shape, local)
        # Template colour (over the frame's lightness, only on its skin), Poisson-blended
        # over the whole face: one region, so the lips and lids are not islands whose own
        # boundary would wash their colour out. The eyes and the mouth's inside keep the
        # frame's colour (weight 0 there).
        holes = np.zeros(face.shape, np.uint8)
        for part in (pose.RIGHT_EYE, pose.LEFT_EYE, pose.INNER_LIPS):
            holes |= _poly(face.shape, local[part])
        open_part = 1.0 - blending.feather(holes, 1.5)
        colour_mask = cv2.erode(face, np.ones((3, 3), np.uint8))
        m = m * open_part
        mixed_a, mixed_b = a + m * (at - a), b + m * (bt - b)
        membrane = blending.lab_membrane(cv2.merge([L, mixed_a, mixed_b]), lab, colour_mask)
        _, mem_a, mem_b = cv2.split(membrane)
        da, db = mixed_a + mem_a - a, mixed_b + mem_b - b
        # Plain skin: a bounded share of the tone; the regions: their own weights.
        bound = np.minimum(1.0, SKIN_SHIFT_MAX / np.maximum(np.sqrt(da * da + db * db), 1e-6))
        w_reg = np.zeros(face.shape, np.float32)
        present = np.zeros(face.shape, np.float32)
        for name in ("lips", "eye_shadow", "cheeks"):
            soft = blending.feather(regions[name], radius / 2)
            w_reg = np.maximum(w_reg, getattr(p, name) * soft)
            present = np.maximum(present, soft)
        w_all = p.colour * self.colour_scale * blending.feather(colour_mask, radius) * open_part
        # change = w_reg delta + (1 - present) skin_tone bounded(delta), bounded = bound delta
        gain = w_all * (w_reg + (1.0 - present) * p.skin_tone * bound)
        out = cv2.merge([out_l, a + gain * da, b + gain * db])
        result = frame.copy()
        result[crop] = blending.from_lab(out)
        return result

    def report(self) -> dict:
        """The template check's notes and what the fold guard did."""
        return {**self.guard.report(), "template_notes": list(self.notes)}

    def close(self) -> None:
        """Nothing to release."""
