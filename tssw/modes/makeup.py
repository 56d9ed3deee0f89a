"""Makeup transfer from a template photo (paper Sec. 5.2, after Guo and Sim 2009).

Per frame: the template is first moved onto the face by the similarity of its stable points
to the frame's (smoothed over the clip, so the template does not jitter with the detector),
then TSSW warps it so its 68 (+ 7 forehead) points land on the frame's. Both images are
split into structure, skin-detail and colour layers in CIELAB (:mod:`blending`):

- detail: ``D = D_frame + w_detail * skin * (D_template - D_frame)``; the eyes, brows and the
  mouth's inside keep the frame's own detail;
- colour: the template's colour (over the frame's lightness) is Poisson-blended into the
  face, which removes a skin-tone mismatch at the face boundary but keeps local colour (lip
  colour, blush, eye shadow); then ``ab = ab_frame + w_colour * (ab_poisson - ab_frame)``;
- structure (the frame's shading) is kept.

Without a template (``template=None``) the mode only smooths the skin:
``D = (1 - smooth * skin) * D_frame``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tssw.errors import LandmarkError
from tssw.landmarks.similarity import smooth_transforms
from tssw.modes import blending, guard, pose
from tssw.modes.base import Clip, check_range


@dataclass(frozen=True)
class MakeupParams:
    """Parameters of the makeup mode.

    template : path of the template photo, or None for skin smoothing only.
    detail : share of the template's skin detail in [0, 1] (Guo and Sim use 1).
    colour : share of the template's colour in [0, 1].
    smooth : skin smoothing in [0, 1] when there is no template.
    """

    template: str | Path | None = None
    detail: float = 0.8
    colour: float = 0.6
    smooth: float = 0.7

    def __post_init__(self):
        check_range("detail", self.detail, 0.0, 1.0)
        check_range("colour", self.colour, 0.0, 1.0)
        check_range("smooth", self.smooth, 0.0, 1.0)
        if self.template is not None and not Path(self.template).is_file():
            raise FileNotFoundError(f"template photo not found: {self.template}")


def load_template(path, detector=None) -> tuple[np.ndarray, np.ndarray]:
    """Read a template photo and find its face: (image (h, w, 3) uint8, points (68, 2)).

    Raises LandmarkError when the photo holds no face, ValueError when it is not an image.
    """
    from tssw.landmarks import DlibDetector

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"template {path} is not an image OpenCV can read")
    faces = (detector or DlibDetector(upsample=1)).detect(image)
    if not faces:
        raise LandmarkError(f"no face found in the template photo {path}")
    return image, faces[0].points.astype(np.float64)


class MakeupMode:
    """Transfer a template's skin detail and colour onto the face of every frame."""

    name = "makeup"

    def __init__(self, params: MakeupParams | None = None, template=None):
        self.params = params or MakeupParams()
        if template is not None:
            self.template, self.template68 = template
        elif self.params.template is not None:
            self.template, self.template68 = load_template(self.params.template)
        else:
            self.template = self.template68 = None
        # Skin smoothing alone moves nothing, so the pipeline skips the warp.
        self.warps = self.template is not None
        self.guard = guard.FoldGuard()

    def prepare(self, clip: Clip) -> None:
        self.clip = clip
        self.guard.reset(clip)
        if self.template is None:
            return
        from tssw.landmarks.forehead import place_forehead

        T = self.template68
        self.template_points = T if clip.forehead is None else np.vstack([T, place_forehead(T)])
        ok = clip.has_face()
        mats = np.tile(np.eye(2, 3), (clip.n_frames, 1, 1))
        for t in np.flatnonzero(ok):
            mats[t] = pose.fit_similarity(T[pose.STABLE68], clip.points[t][pose.STABLE68])
        self.align = smooth_transforms(mats, ok)

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        # The template's points go where the frame's are: the frame's points are the
        # targets, unless reaching them would fold the warp (then part way, guard).
        P = np.array(Q, dtype=np.float64)
        if self.template is None:
            return P
        return self.guard.limit(t, pose.apply(self.align[t], self.template_points), P)

    def source_image(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.template is None:
            return frame, self.clip.control_points(t)
        H, W = frame.shape[:2]
        A = self.align[t]
        aligned = cv2.warpAffine(
            self.template, A, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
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
        S, D, ab = blending.decompose(lab, radius)
        out = np.empty_like(lab)
        if self.template is None:
            out[..., 0] = S + (1.0 - self.params.smooth * skin_f) * D
            out[..., 1:] = ab
        else:
            tlab = blending.to_lab(warped[crop])
            _, Dt, ab_t = blending.decompose(tlab, radius)
            out[..., 0] = S + D + self.params.detail * skin_f * (Dt - D)
            # Template colour over the frame's own lightness, Poisson-blended into the face.
            mixed = np.dstack([lab[..., 0], ab_t])
            colour_src = blending.from_lab(mixed)
            colour_mask = cv2.bitwise_or(skin, blending.lips_mask(face.shape, local))
            colour_mask = cv2.erode(colour_mask, np.ones((3, 3), np.uint8))
            pois = blending.to_lab(blending.poisson_blend(colour_src, frame[crop], colour_mask))
            w = self.params.colour * blending.feather(colour_mask, radius)[..., None]
            out[..., 1:] = ab + w * (pois[..., 1:] - ab)
        result = frame.copy()
        result[crop] = blending.from_lab(out)
        return result

    def report(self) -> dict:
        """What the fold guard did (:mod:`tssw.modes.guard`)."""
        return self.guard.report()

    def close(self) -> None:
        """Nothing to release."""
