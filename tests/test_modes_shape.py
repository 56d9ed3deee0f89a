"""Named shape controls and the fold guard, on the shipped annotated face (resources/faces)."""

import numpy as np
import pytest

from tests.faces import lfpw_face
from tssw import Warper
from tssw.landmarks.forehead import place_forehead
from tssw.lattice import LatticeGrid
from tssw.mba import mba
from tssw.modes import Clip, guard, make_mode, warp_rows
from tssw.modes.shape import CONTROL_NAMES, ShapeEdit, ShapeParams
from tssw.region import face_region

H, W = 360, 640


def _face(scale=0.8, angle=0.0, shift=(0.0, 0.0)):
    """The LFPW face's 68 points moved into an H x W frame (face ~ 45% of the height)."""
    _, pts = lfpw_face()
    c = pts.mean(axis=0)
    k = 0.45 * H / np.ptp(pts[:, 1]) * scale
    a = np.deg2rad(angle)
    R = k * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return (pts - c) @ R.T + (W / 2 + shift[0], H / 2 + shift[1])


def _clip(frames68):
    pts = np.asarray(frames68, dtype=np.float64)
    return Clip(pts, np.array([place_forehead(p) for p in pts]), (H, W), 25.0)


def _targets(clip, **values):
    mode = make_mode("shape", **values)
    mode.prepare(clip)
    return mode, [mode.targets(t, clip.control_points(t)) for t in range(clip.n_frames)]


def test_zero_controls_change_nothing():
    clip = _clip([_face()])
    _, (P,) = _targets(clip)
    assert np.array_equal(P, clip.control_points(0))


@pytest.mark.parametrize(
    ("name", "rows", "check"),
    [
        ("eyes", [37, 38], lambda d, Q: (d[:, 1] < 0).all()),  # upper lids go up
        ("eye_distance", [36], lambda d, Q: (d[:, 0] < 0).all()),  # right eye to image left
        ("face_width", [1, 15], lambda d, Q: d[0, 0] < 0 < d[1, 0]),
        ("jaw", [4, 12], lambda d, Q: d[0, 0] < 0 < d[1, 0]),
        ("chin", [8], lambda d, Q: (d[:, 1] > 0).all()),
        ("forehead", [71], lambda d, Q: (d[:, 1] < 0).all()),
        ("nose_width", [31, 35], lambda d, Q: d[0, 0] < 0 < d[1, 0]),
        ("nose_length", [33], lambda d, Q: (d[:, 1] > 0).all()),
        ("mouth_width", [48, 54], lambda d, Q: d[0, 0] < 0 < d[1, 0]),
        ("smile", [48, 54], lambda d, Q: (d[:, 1] < 0).all()),
        ("lips", [51, 57], lambda d, Q: d[0, 1] < 0 < d[1, 1]),
    ],
)
def test_each_control_moves_its_feature_the_right_way(name, rows, check):
    clip = _clip([_face()])
    Q = clip.control_points(0)
    _, (P,) = _targets(clip, **{name: 0.6})
    d = (P - Q)[rows]
    assert check(d, Q)
    moved = np.flatnonzero(np.abs(P - Q).max(axis=1) > 1e-9)
    # A local control: the eyes' size never moves the mouth, the smile never the eyes.
    if name in ("eyes", "eye_distance"):
        assert set(moved) <= set(range(36, 48))
    if name in ("smile", "lips", "mouth_width"):
        assert set(moved) <= set(range(48, 68))
    _, (Pn,) = _targets(clip, **{name: -0.6})
    assert np.allclose(Pn - Q, -(P - Q), atol=1e-6) or name == "eyes"


def test_controls_scale_and_turn_with_the_head():
    # The same edit on the face turned by 30 degrees and at half size: the displacement
    # turns and shrinks with it.
    base, turned = _face(1.0), _face(0.5, angle=30.0)
    values = {"eyes": 0.5, "jaw": -0.7, "smile": 0.4, "nose_length": 0.3}
    e0, e1 = ShapeEdit(ShapeParams(**values)), ShapeEdit(ShapeParams(**values))
    c0, c1 = _clip([base]), _clip([turned])
    e0.prepare(c0)
    e1.prepare(c1)
    d0 = e0.apply(0, c0.control_points(0)) - c0.control_points(0)
    d1 = e1.apply(0, c1.control_points(0)) - c1.control_points(0)
    a = np.deg2rad(30.0)
    R = 0.5 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    assert np.abs(d0).max() > 2.0
    assert np.allclose(d1, d0 @ R.T, atol=0.05 * np.abs(d0).max())


def test_controls_are_validated():
    with pytest.raises(ValueError, match="eyes must be in"):
        ShapeParams(eyes=1.5)
    with pytest.raises(ValueError, match="unknown shape control"):
        ShapeParams.from_dict({"ears": 0.2})
    with pytest.raises(TypeError):
        make_mode("shape", ears=0.2)


def test_fast_mba_levels_equal_the_engine_mba():
    Q = _clip([_face()]).control_points(0)
    P = Q + np.random.default_rng(1).normal(0, 2.0, Q.shape)
    reg = face_region(np.vstack([Q, P]), H, W, 6)
    pts = np.vstack([P, reg.ring])
    vals = np.vstack([Q - P, np.zeros_like(reg.ring)])
    ok = (pts[:, 0] >= -1) & (pts[:, 0] <= W) & (pts[:, 1] >= -1) & (pts[:, 1] <= H)
    grid = LatticeGrid(H, W, 6)
    ref = grid.evaluate(mba(grid, pts, vals, start_level=reg.start_level), P)
    got = np.zeros_like(P)
    for s, lat in guard.mba_levels((H, W), pts[ok], vals[ok], reg.start_level):
        g = LatticeGrid(H, W, int(round(np.log2(min(H, W) / s))))
        got += g.evaluate(lat, P)
    assert np.abs(got - ref).max() < 1e-6


def _min_det_over_clip(clip, P_list):
    warper = Warper(H, W)
    dets = []
    for t, P in enumerate(P_list):
        Q = clip.control_points(t)
        r = warp_rows(len(P))
        dets.append(guard.jacobian_det(warper.field(Q[r], P[r])).min())
    return min(dets)


def test_guard_limits_a_folding_target():
    # Pull the mouth corners across each other: the raw field folds, the guarded one not.
    clip = _clip([_face()])
    Q = clip.control_points(0)
    P = Q.copy()
    P[[48, 60]] += (Q[54] - Q[48]) * 1.3
    P[[54, 64]] -= (Q[54] - Q[48]) * 1.3
    r = warp_rows(len(P))
    raw = guard.jacobian_det(Warper(H, W).field(Q[r], P[r])).min()
    assert raw < 0
    g = guard.FoldGuard()
    g.reset(clip)
    limited = g.limit(0, Q, P)
    det = guard.jacobian_det(Warper(H, W).field(Q[r], limited[r])).min()
    assert det > guard.MIN_DET
    rep = g.report()
    assert rep["guard_limited"] == 1 and 0 < rep["guard_min_scale"] < 1
    assert "limited" in rep["guard_note"]
    # The limited target is on the way from Q to P, not somewhere else.
    s = rep["guard_min_scale"]
    assert np.allclose(limited, Q + s * (P - Q))


@pytest.mark.parametrize("seed", [0, 1])
def test_extreme_slider_values_never_fold(seed):
    # A moving, turning, small face (the lattice is coarse relative to it) with every control
    # at an end of its range, through the real temporal warper.
    rng = np.random.default_rng(seed)
    frames = [_face(0.6, angle=-20 + 8 * t, shift=(6 * t, -3 * t)) for t in range(5)]
    clip = _clip(frames)
    corners = [{n: 1.0 for n in CONTROL_NAMES}, {n: -1.0 for n in CONTROL_NAMES}]
    corners += [{n: float(rng.choice([-1.0, 1.0])) for n in CONTROL_NAMES} for _ in range(2)]
    for values in corners:
        mode, P_list = _targets(clip, **values)
        assert _min_det_over_clip(clip, P_list) > guard.MIN_DET, values
        assert mode.report()["guard_frames"] == clip.n_frames


def test_cli_options_reach_the_mode():
    from tssw.cli import build_parser
    from tssw.cli._look import look_from_args

    def mode_params(args):
        return look_from_args(args).render_kwargs()["params"]

    args = build_parser().parse_args(
        ["render", "in.mp4", "-o", "out.mp4", "--mode", "shape", "--eyes", "0.2", "--jaw",
         "-0.3", "--lips", "0.5"]
    )  # fmt: skip
    assert mode_params(args) == {"eyes": 0.2, "jaw": -0.3, "lips": 0.5}
    args = build_parser().parse_args(
        ["render", "in.mp4", "-o", "o.mp4", "--mode", "beauty", "--nose-width", "-0.4"]
    )
    params = mode_params(args)
    assert params["shape"] == {"nose_width": -0.4}
    make_mode("beauty", **params)  # accepted by the engine
    with pytest.raises(ValueError, match="nose_width must be in"):
        make_mode("beauty", **{**params, "shape": {"nose_width": -2.0}})


def test_beauty_takes_the_sliders_on_top_of_its_target():
    clip = _clip([_face(), _face(angle=5.0)])
    plain = make_mode("beauty", strength=1.0)
    plain.prepare(clip)
    both = make_mode("beauty", strength=1.0, shape={"chin": 0.8})
    both.prepare(clip)
    Q = clip.control_points(1)
    d = both.targets(1, Q) - plain.targets(1, Q)
    assert d[8, 1] > 1.0  # the chin lower than beauty alone puts it
    assert np.abs(d[36:48]).max() < 1e-9  # the eyes where beauty put them


def test_cli_makeup_options_reach_the_mode():
    from tssw.cli import build_parser
    from tssw.cli._look import look_from_args

    args = build_parser().parse_args(
        ["render", "in.mp4", "-o", "o.mp4", "--mode", "makeup", "--skin-tone", "0.1",
         "--lip-colour", "0.5", "--template-face", "1"]
    )  # fmt: skip
    p = look_from_args(args).render_kwargs()["params"]
    assert (p["skin_tone"], p["lips"], p["template_face"]) == (0.1, 0.5, 1)
    assert "cheeks" not in p  # left out: the mode's default


def test_expression_at_its_extreme_never_folds():
    # c = 3 on a mouth opening wide while the head turns: unguarded, the field folds.
    from tests._faces import mean_face, open_mouth, place

    neutral = place(mean_face(), 60, 0, (320, 180))
    frames = [place(open_mouth(mean_face(), 0.05 + 0.1 * t), 60, -10 + 5 * t, (320, 180))
              for t in range(5)]  # fmt: skip
    clip = _clip([neutral, *frames])
    mode = make_mode("expression", c=3.0, neutral=0)
    mode.prepare(clip)
    P = [mode.targets(t, clip.control_points(t)) for t in range(clip.n_frames)]
    assert _min_det_over_clip(clip, P) > guard.MIN_DET
    assert mode.report()["guard_limited"] >= 3
