"""Makeup transfer and the blending helpers, on the bundled sample's real frames."""

import cv2
import numpy as np
import pytest

from tests._render_data import sample_frames
from tssw import Warper
from tssw.errors import LandmarkError
from tssw.landmarks import DlibDetector
from tssw.modes import Clip, blending, warp_rows
from tssw.modes.makeup import MakeupMode, MakeupParams


@pytest.fixture(scope="module")
def frames():
    fs = sample_frames(40)
    det = DlibDetector()
    pts = np.array([det.detect(f)[0].points for f in (fs[5], fs[30])])
    return [fs[5], fs[30]], pts


def _template(tmp_path, frame, pts, name="template.png"):
    # A face crop of another frame, enlarged, with a warm tint: a real photo of a face.
    x0, y0 = (pts.min(axis=0) - 40).astype(int)
    x1, y1 = (pts.max(axis=0) + 40).astype(int)
    crop = cv2.resize(frame[max(y0, 0) : y1, max(x0, 0) : x1], None, fx=2, fy=2)
    crop = np.clip(crop * np.array([0.85, 0.9, 1.2]), 0, 255).astype(np.uint8)
    path = tmp_path / name
    cv2.imwrite(str(path), crop)
    return path


def test_poisson_blend_identity_and_offset_removal():
    dst = sample_frames(1)[0]
    mask = np.zeros(dst.shape[:2], np.uint8)
    cv2.circle(mask, (180, 150), 50, 255, -1)
    same = blending.poisson_blend(dst, dst, mask)
    assert np.abs(same.astype(int) - dst).max() <= 2
    brighter = np.clip(dst.astype(int) + 25, 0, 255).astype(np.uint8)
    out = blending.poisson_blend(brighter, dst, mask)
    inner = cv2.erode(mask, np.ones((9, 9), np.uint8)) > 0
    # A constant offset has zero gradient: Poisson blending takes it away.
    assert np.abs(out[inner].astype(int) - dst[inner]).mean() < 3
    assert np.array_equal(out[mask == 0], dst[mask == 0])


def test_makeup_transfers_only_inside_the_face(tmp_path, frames):
    (f0, f1), pts = frames
    path = _template(tmp_path, f1, pts[1])
    mode = MakeupMode(MakeupParams(template=path, detail=1.0, colour=1.0))
    clip = Clip(points=pts[:1], forehead=None, size=f0.shape[:2])
    mode.prepare(clip)
    Q = clip.control_points(0)
    P = mode.targets(0, Q)
    image, S = mode.source_image(0, f0)
    rows = warp_rows(len(P))
    warped, _ = Warper(*f0.shape[:2]).warp(image, S[rows], P[rows])
    out = mode.composite(0, f0, warped, Q, P)
    face = blending.face_mask(f0.shape[:2], pts[0])
    grown = cv2.dilate(face, np.ones((21, 21), np.uint8))
    assert np.array_equal(out[grown == 0], f0[grown == 0])
    # The template's warm tint arrives in the cheeks (its colour) but not in the eyes.
    lab_in, lab_out = blending.to_lab(f0), blending.to_lab(out)
    cheek = (int(pts[0][2, 0] * 0.5 + pts[0][30, 0] * 0.5), int(pts[0][30, 1]))
    x, y = cheek
    assert (
        lab_out[y - 3 : y + 3, x - 3 : x + 3, 2].mean()
        > lab_in[y - 3 : y + 3, x - 3 : x + 3, 2].mean() + 1
    )


def test_skin_smoothing_reduces_skin_detail(frames):
    (f0, _), pts = frames
    mode = MakeupMode(MakeupParams(template=None, smooth=1.0))
    assert mode.warps is False
    mode.prepare(Clip(points=pts[:1], forehead=None, size=f0.shape[:2]))
    out = mode.composite(0, f0, f0, pts[0], pts[0])
    skin = cv2.subtract(blending.face_mask(f0.shape[:2], pts[0], shrink=0.1),
                        blending.feature_mask(f0.shape[:2], pts[0])) > 0  # fmt: skip

    def detail(img):  # high-pass energy of the lightness on the skin
        L = blending.to_lab(img)[..., 0]
        return np.abs(L - cv2.GaussianBlur(L, (0, 0), 2.0))[skin].mean()

    assert detail(out) < 0.6 * detail(f0)


def test_template_without_a_face_is_refused(tmp_path, frames):
    (f0, _), _ = frames
    path = tmp_path / "wall.png"
    cv2.imwrite(str(path), cv2.resize(f0[:60, :80], (320, 240)))  # background only
    with pytest.raises(LandmarkError, match="no face found in the template"):
        MakeupMode(MakeupParams(template=path))
    with pytest.raises(FileNotFoundError):
        MakeupParams(template=tmp_path / "missing.png")
    with pytest.raises(ValueError, match="^colour must be in"):
        MakeupParams(colour=1.2)
