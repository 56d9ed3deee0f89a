"""Makeup's fold guard on a face like the development clip's: a frontal template on a
target whose outline has slid against its eyes and nose (a head turned ~15 degrees),
where reaching every target point would fold the field (as on the shared clip, where
the unguarded field's determinant reaches -0.6).

The target is the bundled sample's real frames with the jaw and brows' outer ends moved by
the warper; the template is the shipped LFPW photo with its human annotations.
"""

import numpy as np
import pytest

from tests._render_data import sample_frames
from tests.faces import lfpw_face
from tssw import Warper
from tssw.landmarks import DlibDetector
from tssw.modes import Clip, blending, guard, warp_rows
from tssw.modes import template as tpl
from tssw.modes.makeup import MakeupMode, MakeupParams

FRAMES = (0, 1, 2, 3)  # the speaker's mouth closed: the template's is too


class _Face:
    def __init__(self, points):
        self.points = np.asarray(points, dtype=np.float64)


def _turn(points: np.ndarray, amount: float) -> np.ndarray:
    """The face's outline (jaw) slid sideways by ``amount`` face widths against its inner
    features, the far end of the outline pulled in: a turned head's foreshortening."""
    p = points.copy()
    width = np.ptp(p[:17, 0])
    side = np.linspace(1.0, 0.4, 17)  # the near side moves most
    p[:17, 0] -= amount * width * side
    return p


@pytest.fixture(scope="module")
def turned():
    frames = sample_frames(FRAMES[-1] + 1)
    det = DlibDetector()
    out, pts = [], []
    for t in FRAMES:
        f = frames[t]
        q = det.detect(f)[0].points.astype(np.float64)
        p = _turn(q, 0.1)
        r = warp_rows(68)
        img, _ = Warper(*f.shape[:2]).warp(f, q[r], p[r])
        out.append(img)
        pts.append(p)
    return out, np.array(pts)


def test_the_turned_target_would_fold_without_the_guard(turned):
    frames, pts = turned
    img, tp = lfpw_face()
    mode = MakeupMode(MakeupParams(), tpl.prepare_template(img, [_Face(tp)]))
    mode.prepare(Clip(points=pts, forehead=None, size=frames[0].shape[:2]))
    _, S = mode.source_image(0, frames[0])
    r = warp_rows(68)
    within = guard.transfer_region(pts[0])
    assert guard.field_min_det(S[r], pts[0][r], frames[0].shape[:2], within=within) < 0.0


def test_makeup_field_keeps_its_determinant_above_the_bound_over_the_face(turned):
    frames, pts = turned
    img, tp = lfpw_face()
    mode = MakeupMode(MakeupParams(), tpl.prepare_template(img, [_Face(tp)]))
    clip = Clip(points=pts, forehead=None, size=frames[0].shape[:2])
    mode.prepare(clip)
    warper = Warper(*frames[0].shape[:2])  # the render's default: temporal, one shot
    r = warp_rows(68)
    lows = []
    for t, frame in enumerate(frames):
        Q = clip.control_points(t)
        P = mode.targets(t, Q)
        image, S = mode.source_image(t, frame)
        _, field = warper.warp(image, S[r], P[r])
        face = blending.face_mask(frame.shape[:2], pts[t]) > 0
        moved = np.abs(field).max(axis=0) > 1e-3
        lows.append(guard.jacobian_det(field)[face & moved].min())
        # The template's eye corners, brows and lips stay near the frame's (8% of the face's
        # width; 13% before the guard): the points near the fold gave way, not all.
        width = np.ptp(Q[:17, 0])
        fixed = np.array(guard.FIXED_ROWS)
        assert np.linalg.norm(P[fixed] - Q[fixed], axis=1).max() < 0.08 * width
    assert min(lows) > guard.MIN_DET, lows


def _mode(frames, pts):
    img, tp = lfpw_face()
    mode = MakeupMode(MakeupParams(), tpl.prepare_template(img, [_Face(tp)]))
    clip = Clip(points=pts, forehead=None, size=frames[0].shape[:2])
    mode.prepare(clip)
    return mode, clip


def test_the_limit_is_the_same_in_any_frame_order_and_coherent(turned):
    frames, pts = turned
    forward, clip = _mode(frames, pts)
    backward, _ = _mode(frames, pts)
    order = list(range(len(FRAMES)))
    got_f = {t: forward.targets(t, clip.control_points(t)) for t in order}
    got_b = {t: backward.targets(t, clip.control_points(t)) for t in order[::-1]}
    for t in order:  # a preview, a range or a chunk of the export: the same targets
        np.testing.assert_array_equal(got_f[t], got_b[t])
    g = forward.guard
    for t in order:
        own, applied = g.raw[t][0], g._weights[t]
        assert (applied <= own + 1e-12).all()  # never less limited than the frame alone
        assert g.scales[t][1] >= guard.DENSE_MIN
        assert (own < 1).any()  # the frame needed limiting
