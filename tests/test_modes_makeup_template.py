"""The makeup template's guards: turned, several faces, no face, occluded; bounded skin tone.

Generated templates are built from the shipped LFPW photo (resources/faces); the real
turned photos of /work/shared/data/landmarks are used when present.
"""

from pathlib import Path

import cv2
import numpy as np
import pytest

from tests._render_data import sample_frames
from tests.faces import lfpw_face
from tssw import Warper
from tssw.errors import LandmarkError
from tssw.landmarks import DlibDetector
from tssw.modes import Clip, blending, warp_rows
from tssw.modes import template as tpl
from tssw.modes.makeup import SKIN_SHIFT_MAX, MakeupMode, MakeupParams, region_masks

SHARED = Path("/work/shared/data/landmarks")


@pytest.fixture(scope="module")
def detector():
    return DlibDetector(upsample=1)


@pytest.fixture(scope="module")
def target():
    f = sample_frames(6)[5]
    return f, DlibDetector().detect(f)[0].points.astype(np.float64)


class _Face:
    def __init__(self, points):
        self.points = np.asarray(points, dtype=np.float64)


def _projected(yaw_deg, pitch_deg=0.0, size=(600, 600)):
    """68 points whose pose rows are the generic face turned by yaw and pitch, projected."""
    h, w = size
    a, b = np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)
    Ry = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    X = tpl._MODEL @ (Rx @ Ry).T + (0, 0, 2400.0)
    f = 2.0 * float(max(h, w))
    uv = f * X[:, :2] / X[:, 2:] + (w / 2, h / 2)
    pts = np.tile([w / 2.0, h / 2.0], (68, 1))
    pts[tpl._MODEL_ROWS] = uv
    return pts


@pytest.mark.parametrize("pitch", [0, 25, -30])
def test_head_pose_recovers_a_projected_pitch(pitch):
    _, got = tpl.head_pose(_projected(0, pitch), (600, 600))
    assert abs(got - pitch) < 3


def _turned(points, amount):
    """The face's image-left half squeezed towards the nose: a head turned to the left."""
    p = np.asarray(points, dtype=np.float64).copy()
    nose_x = p[27:31, 0].mean()
    left = p[:, 0] < nose_x
    p[left, 0] = nose_x - (1 - amount) * (nose_x - p[left, 0])
    return p


def test_yaw_reads_frontal_faces_as_frontal_and_turned_ones_as_turned():
    from tssw.landmarks.layout import mean_shape68, mirror68

    frontal = mean_shape68() * 200 + 300
    assert abs(tpl.head_pose(frontal, (600, 600))[0]) < 1
    f0 = sample_frames(1)[0]
    real = DlibDetector().detect(f0)[0].points  # the bundled GRID speaker, near frontal
    assert abs(tpl.head_pose(real, f0.shape[:2])[0]) < 12
    yaw, _ = tpl.head_pose(_turned(frontal, 0.7), (600, 600))
    assert yaw < -25  # squeezed left half: looking towards the image's left
    back, _ = tpl.head_pose(mirror68(_turned(frontal, 0.7), 600), (600, 600))
    assert back == pytest.approx(-yaw, abs=0.5)


def test_a_face_turned_beyond_40_degrees_is_refused():
    img, pts = lfpw_face()
    # The far cheek's points beyond the nose tip: a profile.
    with pytest.raises(LandmarkError, match="turned about 50 degrees.*within 40"):
        tpl.prepare_template(img, [_Face(_turned(pts, 1.2))], name="side.png")
    with pytest.raises(LandmarkError, match="tilted"):
        tpl.prepare_template(img, [_Face(_projected(0, 50, img.shape[:2]))])


def test_no_face_is_refused():
    img, _ = lfpw_face()
    with pytest.raises(LandmarkError, match="no face found in the template photo x.png"):
        tpl.prepare_template(img, [], name="x.png")


def test_several_faces_use_the_largest_and_say_so(detector):
    img, _ = lfpw_face()
    h, w = img.shape[:2]
    small = cv2.resize(img, None, fx=0.6, fy=0.6)
    canvas = np.hstack([img, np.zeros((h, small.shape[1], 3), np.uint8)])
    canvas[: small.shape[0], w:] = small
    faces = detector.detect(canvas)
    assert len(faces) == 2
    t = tpl.prepare_template(canvas, faces, name="two.png")
    assert t.points[:, 0].max() < w  # the large one, on the left
    assert any("2 faces: using the largest" in n for n in t.notes)
    other = tpl.prepare_template(canvas, faces, face_index=1)
    assert other.points[:, 0].min() > w
    with pytest.raises(LandmarkError, match="template_face 2 does not exist"):
        tpl.prepare_template(canvas, faces, face_index=2)


def _occluded(img, pts):
    """The photo with sunglasses (dark lenses and bridge) and a green 'hand' on one cheek."""
    out = img.copy()
    width = np.ptp(pts[:, 0])
    for eye in (range(36, 42), range(42, 48)):
        c = pts[list(eye)].mean(axis=0).astype(int)
        cv2.ellipse(out, tuple(c), (int(0.16 * width), int(0.1 * width)), 0, 0, 360,
                    (20, 20, 25), -1)  # fmt: skip
    cv2.line(out, tuple(pts[39].astype(int)), tuple(pts[42].astype(int)), (20, 20, 25), 6)
    cheek = (0.5 * (pts[3] + pts[31])).astype(int)
    r = int(0.12 * width)
    cv2.rectangle(out, tuple(cheek - r), tuple(cheek + r), (40, 160, 40), -1)
    return out, cheek, r


def test_occluders_in_the_template_are_masked_and_not_transferred(tmp_path, target):
    img, pts = lfpw_face()
    occluded, cheek, r = _occluded(img, pts)
    clean_t = tpl.prepare_template(img, [_Face(pts)])
    occ_t = tpl.prepare_template(occluded, [_Face(pts)])
    alpha = occ_t.image[..., 3]
    x, y = cheek
    assert alpha[y - r // 2 : y + r // 2, x - r // 2 : x + r // 2].mean() < 10, "hand masked"
    assert occ_t.masked > clean_t.masked + 0.05
    assert any("not skin" in n for n in occ_t.notes)
    # Transferred onto a real frame, the green hand does not arrive on the target's cheek.
    frame, fpts = target

    def run(template):
        mode = MakeupMode(MakeupParams(colour=1.0, skin_tone=1.0, cheeks=1.0), template)
        clip = Clip(points=fpts[None], forehead=None, size=frame.shape[:2])
        mode.prepare(clip)
        Q = clip.control_points(0)
        P = mode.targets(0, Q)
        image, S = mode.source_image(0, frame)
        rows = warp_rows(len(P))
        warped, _ = Warper(*frame.shape[:2]).warp(image, S[rows], P[rows])
        return mode.composite(0, frame, warped, Q, P)

    out_clean, out_occ = run(clean_t), run(occ_t)
    fc = (0.5 * (fpts[3] + fpts[31])).astype(int)
    win = (slice(fc[1] - 4, fc[1] + 4), slice(fc[0] - 4, fc[0] + 4))
    a_in = blending.to_lab(frame)[..., 1][win].mean()
    a_occ = blending.to_lab(out_occ)[..., 1][win].mean()
    assert a_occ > a_in - 2.0, "green (negative a) came through"
    assert abs(a_occ - blending.to_lab(out_clean)[..., 1][win].mean()) < 3.0


def test_skin_tone_shift_is_bounded_and_regions_take_the_colour(tmp_path, target):
    frame, fpts = target
    img, pts = lfpw_face()
    warm = np.clip(img * np.array([0.6, 0.8, 1.5]), 0, 255).astype(np.uint8)  # orange skin
    lips = blending.lips_mask(img.shape[:2], pts) > 0
    warm[lips] = (0.4 * warm[lips] + 0.6 * np.array([60, 30, 210])).astype(np.uint8)  # lipstick
    t = tpl.prepare_template(warm, [_Face(pts)])
    mode = MakeupMode(MakeupParams(), t)  # the defaults
    clip = Clip(points=fpts[None], forehead=None, size=frame.shape[:2])
    mode.prepare(clip)
    Q = clip.control_points(0)
    P = mode.targets(0, Q)
    image, S = mode.source_image(0, frame)
    rows = warp_rows(len(P))
    warped, _ = Warper(*frame.shape[:2]).warp(image, S[rows], P[rows])
    out = mode.composite(0, frame, warped, Q, P)
    shift = np.linalg.norm(blending.to_lab(out)[..., 1:] - blending.to_lab(frame)[..., 1:], axis=2)
    regions = region_masks(frame.shape[:2], fpts)
    face = blending.face_mask(frame.shape[:2], fpts, shrink=0.05) > 0
    inside = np.zeros(frame.shape[:2], bool)
    for m in regions.values():
        inside |= cv2.dilate(m, np.ones((15, 15), np.uint8)) > 0
    plain = face & ~inside
    assert shift[plain].max() <= SKIN_SHIFT_MAX + 1.0  # the bound (plus 8-bit rounding)
    assert shift[plain].mean() < 0.5 * shift[regions["lips"] > 0].mean()


@pytest.mark.skipif(not SHARED.is_dir(), reason="needs /work/shared/data/landmarks")
def test_real_turned_photos_are_mirrored(detector):
    # eos/image_0010 (about 38 degrees): the visible half is used. It is the only shared
    # photo clearly between the thresholds (lfpw/image_0003 measures 19.8-20.1 degrees,
    # on the 20-degree threshold, depending on the landmark fit).
    for name in ("eos/image_0010.png",):
        img = cv2.imread(str(SHARED / name))
        t = tpl.prepare_template(img, detector.detect(img), name=name)
        assert 20 < abs(t.yaw) < 40
        assert any("mirrored" in n for n in t.notes), t.notes
        # The hidden half now looks like the visible one: left-right colour statistics close.
        p = t.points
        mid = p[[27, 30, 33, 51, 57, 8], 0].mean()
        hull = tpl.face_hull_mask(img.shape[:2], p) > 0
        xs = np.arange(img.shape[1])[None, :].repeat(img.shape[0], 0)
        lab = blending.to_lab(t.image[..., :3])[..., 0]
        left, right = lab[hull & (xs < mid)].mean(), lab[hull & (xs >= mid)].mean()
        orig = blending.to_lab(img)[..., 0]
        o_left, o_right = orig[hull & (xs < mid)].mean(), orig[hull & (xs >= mid)].mean()
        assert abs(left - right) <= abs(o_left - o_right) + 1.0
