"""Beauty mode: the bundled training set, the kernel target, LM and the per-frame carry."""

import numpy as np
import pytest

from tests._faces import mean_face, open_mouth, place
from tssw.modes import beauty_set, pose
from tssw.modes.base import Clip
from tssw.modes.beauty import BeautyMode, BeautyModel, BeautyParams


@pytest.fixture(scope="module")
def training():
    return beauty_set.load()


def test_bundled_set_is_normalized_and_split(training):
    assert len(training.scores) > 3000
    iod = [pose.interocular(s) for s in training.shapes[:50]]
    np.testing.assert_allclose(iod, 1.0, atol=2e-3)  # float16 storage
    assert (training.sex == "F").sum() > 1000 and (training.sex == "M").sum() > 1000
    assert 0.5 < training.train.mean() < 0.7
    assert 1.0 <= training.scores.min() and training.scores.max() <= 5.0


def test_normalize_removes_similarity(training):
    s = training.shapes[7]
    np.testing.assert_allclose(beauty_set.normalize(place(s, 143, 33, (10, -40))), s, atol=1e-9)


def test_delaunay_edges_cover_the_66_points(training):
    e = beauty_set.delaunay_edges(training.shapes.mean(axis=0))
    assert 160 < len(e) < 190  # the paper reports 174 for its 66 points
    assert set(np.unique(e)) == set(pose.TO66)


def test_lm_recovers_edge_lengths(training):
    m = BeautyModel(training.for_sex("F"))
    face = training.shapes[3]
    # Own distances as the target: the fit must return the face itself.
    m_target = m.target_distances
    m.target_distances = lambda v: v
    np.testing.assert_allclose(m.beautify(face), face, atol=1e-6)
    m.target_distances = m_target
    out = m.beautify(face)
    target = m.target_distances(beauty_set.distance_vectors(face, m.edges))
    got = beauty_set.distance_vectors(out, m.edges)
    before = np.abs(beauty_set.distance_vectors(face, m.edges) - target).mean()
    assert np.abs(got - target).mean() < 0.1 * before


def test_edit_raises_held_out_predicted_rating(training):
    """A ridge predictor fitted on the training split rates held-out edits higher."""
    f = training.for_sex("F")
    tr, te = f.subset(f.train), f.subset(~f.train)
    m = BeautyModel(tr)
    X = m.V - m.V.mean(0)
    w = np.linalg.solve(X.T @ X + 10 * np.eye(X.shape[1]), X.T @ (tr.scores - tr.scores.mean()))
    faces = te.shapes[:40]
    edited = np.array([m.beautify(s) for s in faces])
    gain = (
        beauty_set.distance_vectors(edited, m.edges) - beauty_set.distance_vectors(faces, m.edges)
    ) @ w
    assert gain.mean() > 0.03 and (gain > 0).mean() > 0.5
    moved = np.linalg.norm(edited - faces, axis=2).mean(axis=1)
    assert moved.max() < 0.08  # under 8% of the eye distance: still the same person


def test_mode_carries_the_edit_by_pose_and_keeps_expression():
    base = mean_face()
    frames = np.array([place(base), place(open_mouth(base, 0.3), 100, 20, (200, 160))])
    mode = BeautyMode(BeautyParams(strength=1.0, sex="F"))
    mode.prepare(Clip(points=frames, forehead=None, size=(288, 360)))
    assert mode.neutral == 0
    d0 = mode.targets(0, frames[0]) - frames[0]
    d1 = mode.targets(1, frames[1]) - frames[1]
    a = np.deg2rad(20)
    R = 100 / 80 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    np.testing.assert_allclose(d1, d0 @ R.T, atol=1e-6)
    assert np.abs(d0).max() > 0.2  # a visible edit in pixels
    half = BeautyMode(BeautyParams(strength=0.5, sex="F"))
    half.prepare(Clip(points=frames, forehead=None, size=(288, 360)))
    np.testing.assert_allclose(half.targets(1, frames[1]) - frames[1], d1 / 2, atol=1e-9)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"strength": 1.5}, "strength"),
        ({"strength": -0.1}, "strength"),
        ({"sex": "X"}, "sex"),
        ({"sigma": 0}, "sigma"),
    ],
)
def test_bad_parameters_are_named(kw, name):
    with pytest.raises(ValueError, match=f"^{name} must"):
        BeautyParams(**kw)


def test_user_set_in_pixels(tmp_path, training):
    shapes = np.array([place(s, 90 + i, i, (100, 100)) for i, s in enumerate(training.shapes[:20])])
    path = tmp_path / "mine.npz"
    np.savez(path, shapes=shapes, scores=np.linspace(1, 5, 20))
    mine = beauty_set.load(path)
    np.testing.assert_allclose(mine.shapes, training.shapes[:20], atol=1e-9)
    BeautyMode(BeautyParams(training_set=path, sex="any"))
    bad = tmp_path / "bad.npz"
    np.savez(bad, points=shapes)
    with pytest.raises(ValueError, match="not a shapes file"):
        beauty_set.load(bad)


def test_kernel_target_is_continuous_in_the_face(training):
    """Walking from one face to another, the target never jumps when neighbours trade places.

    With a hard cut at the k-th neighbour the target jumped at each swap (up to 3 px of a
    260 px face for a 0.25 px change of the points); with the fade it changes in proportion.
    """
    m = BeautyModel(training.for_sex("F"))
    v0 = beauty_set.distance_vectors(training.shapes[11], m.edges)
    v1 = beauty_set.distance_vectors(training.shapes[400], m.edges)
    s = np.linspace(0.0, 1.0, 801)
    targets = np.array([m.target_distances((1 - a) * v0 + a * v1) for a in s])
    steps = np.linalg.norm(np.diff(targets, axis=0), axis=1)
    swaps = sum(
        set(m.tree.query((1 - a) * v0 + a * v1, k=m.k)[1])
        != set(m.tree.query((1 - b) * v0 + b * v1, k=m.k)[1])
        for a, b in zip(s[:-1], s[1:], strict=True)
    )
    assert swaps >= 3  # the walk does cross the hard cut's discontinuities
    assert steps.max() < 8 * np.median(steps)


def test_neutral_shape_averages_frames_from_across_the_clip():
    """Equally neutral frames are averaged from the whole clip, not the first few in a row."""
    from tssw.modes.base import NEUTRAL_MAX, neutral_shape

    base = mean_face()
    T = 4 * NEUTRAL_MAX
    drift = np.linspace(-1.0, 1.0, T)  # a slow, pose-like error of one jaw point (normalized)
    frames = np.array([place(base) for _ in range(T)])
    frames[:, 3, 0] += 80 * 0.02 * drift
    _, shape = neutral_shape(Clip(points=frames, forehead=None, size=(288, 360)), None)
    # The mean of frames spread over the clip cancels the drift; 10% in a row would not.
    assert abs(shape[3, 0] - place(base)[3, 0]) < 0.05 * 80 * 0.02


def test_neutral_shape_of_a_talking_clip_keeps_the_mouth_closed():
    """Frames a little open (within the old 0.05 slack) do not open the neutral mouth."""
    from tssw.modes.base import neutral_shape

    base = mean_face()
    rng = np.random.default_rng(3)
    opening = np.where(rng.random(200) < 0.3, 0.0, rng.uniform(0.02, 0.04, 200))
    frames = np.array([place(open_mouth(base, a)) for a in opening])
    _, shape = neutral_shape(Clip(points=frames, forehead=None, size=(288, 360)), None)
    closed = pose.mouth_openness(place(base)[None])[0]
    assert pose.mouth_openness(shape[None])[0] < closed + 0.002
