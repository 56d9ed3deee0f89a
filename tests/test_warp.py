import numpy as np
import pytest

import tssw
from tests.faces import lfpw_face


@pytest.fixture(scope="module")
def face():
    return lfpw_face()


@pytest.mark.parametrize("method", tssw.METHODS)
def test_identity_edit_leaves_the_frame_unchanged(face, method):
    img, pts = face
    w = tssw.Warper(*img.shape[:2], method=method)
    for _ in range(2):
        out, field = w.warp(img, pts, pts)
        assert np.array_equal(out, img)
        assert np.abs(field).max() < 1e-6


@pytest.mark.parametrize("method", tssw.METHODS)
def test_known_displacement_moves_a_marked_pixel(face, method):
    img, pts = face
    img = img.copy()
    d = np.array([4.0, -3.0])
    # The face content at Q = P + d must appear at P: mark a pixel at the nose tip of Q.
    P = pts.copy()
    Q = P + d
    qx, qy = np.round(Q[30]).astype(int)
    img[qy - 1 : qy + 2, qx - 1 : qx + 2] = (0, 255, 0)
    w = tssw.Warper(*img.shape[:2], method=method)
    out, field = w.warp(img, Q, P)
    green = (out[..., 1] > 150) & (out[..., 2] < 90) & (out[..., 0] < 90)
    ys, xs = np.nonzero(green)
    assert len(xs) > 0
    centre = np.array([xs.mean(), ys.mean()])
    assert np.linalg.norm(centre - P[30]) < 1.0
    px, py = np.round(P[30]).astype(int)
    np.testing.assert_allclose(field[:, py, px], d, atol=0.5)


@pytest.mark.parametrize("method", tssw.METHODS)
def test_background_outside_the_roi_is_untouched(face, method):
    img, pts = face
    P = pts.copy()
    P[48:68, 1] += 6  # open the mouth
    w = tssw.Warper(*img.shape[:2], method=method)
    out, field = w.warp(img, pts, P)
    mask = np.ones(img.shape[:2], bool)
    if w.stats["roi"] is not None:
        x0, y0, x1, y1 = w.stats["roi"]
        mask[y0:y1, x0:x1] = False
    assert np.array_equal(out[mask], img[mask])
    assert not np.any(field[:, mask])
    assert w.stats["points_used"] == 68
    assert w.stats["residual_rms"] < 1.5


def test_tssw_uses_mba_first_then_cg_and_reset_restarts(face):
    img, pts = face
    P = pts.copy()
    P[48:68, 1] += 4
    w = tssw.Warper(*img.shape[:2])
    w.warp(img, pts, P)
    assert w.stats["cg_iterations"] == 0
    w.warp(img, pts + 0.5, P + 0.5)
    assert w.stats["cg_iterations"] > 0
    w.reset()
    w.warp(img, pts, P)
    assert w.stats["cg_iterations"] == 0


def test_nan_landmarks_are_skipped_and_counted(face):
    img, pts = face
    Q = pts.copy()
    Q[:5] = np.nan
    w = tssw.Warper(*img.shape[:2])
    w.warp(img, Q, pts)
    assert w.stats["points_used"] == 63


def test_warp_image_maps_a_template_of_another_size(face):
    img, pts = face
    small = img[::2, ::2]
    w = tssw.Warper(*img.shape[:2])
    out, field = w.warp_image(small, pts / 2, pts)
    assert out.shape == img.shape
    # the half-size template lands on the full-size face: compare a central patch
    cy, cx = np.round(pts[30][::-1]).astype(int)
    a = out[cy - 20 : cy + 20, cx - 20 : cx + 20].astype(float)
    b = img[cy - 20 : cy + 20, cx - 20 : cx + 20].astype(float)
    assert np.abs(a - b).mean() < 12


def test_malformed_input_raises_value_errors(face):
    img, pts = face
    w = tssw.Warper(*img.shape[:2])
    with pytest.raises(ValueError, match="frame is"):
        w.warp(img[:100], pts, pts)
    with pytest.raises(ValueError, match=r"\(K, 2\)"):
        w.warp(img, pts, pts[:10])
    with pytest.raises(ValueError, match="no usable point"):
        w.warp(img, np.full_like(pts, np.nan), pts)
    with pytest.raises(ValueError, match="outside the frame"):
        w.warp(img, pts + 5000, pts + 5000)
    with pytest.raises(ValueError, match="method"):
        tssw.Warper(10, 10, method="nope")
    with pytest.raises(ValueError, match="alpha"):
        tssw.Warper(10, 10, alpha=0)


def test_step_advances_the_state_like_warp(face):
    img, pts = face
    rng = np.random.default_rng(5)
    seq = [pts + rng.normal(0, 1, pts.shape) for _ in range(4)]
    a = tssw.Warper(*img.shape[:2])
    b = tssw.Warper(*img.shape[:2])
    for q in seq[:3]:
        p = q.copy()
        p[48:68, 1] += 4
        a.warp(img, q, p)
        b.step(q, p)
    np.testing.assert_array_equal(a.psi, b.psi)
    p = seq[3].copy()
    p[48:68, 1] += 4
    out_a, field_a = a.warp(img, seq[3], p)
    out_b, field_b = b.warp(img, seq[3], p)
    assert np.array_equal(out_a, out_b) and np.array_equal(field_a, field_b)
