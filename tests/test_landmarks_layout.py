"""Layout constants, the 68/66 mapping and the similarity fit."""

import os

import numpy as np
import pytest

from tssw.landmarks import layout
from tssw.landmarks.similarity import (
    apply_similarity,
    fit_similarity,
    invert,
    similarity_from_params,
    similarity_params,
)

PERM_FILE = "/work/shared/data/shapes/ibug68_mirror_perm_0based.txt"


def test_groups_partition_68():
    groups = (
        layout.JAW
        + layout.BROWS
        + layout.NOSE
        + layout.EYES
        + layout.OUTER_LIPS
        + layout.INNER_LIPS
    )
    assert sorted(groups) == list(range(68))


def test_to66_drops_inner_corners_and_to68_restores():
    pts = np.random.default_rng(0).normal(size=(3, 68, 2))
    p66 = layout.to66(pts)
    assert p66.shape == (3, 66, 2)
    assert 60 not in layout.TO66 and 64 not in layout.TO66 and len(layout.TO66) == 66
    back = layout.to68(p66)
    keep = list(layout.TO66)
    np.testing.assert_array_equal(back[:, keep], pts[:, keep])
    assert np.isnan(back[:, [60, 64]]).all()
    est = layout.to68(p66, fill="outer")
    assert np.isfinite(est).all()
    with pytest.raises(ValueError):
        layout.to66(np.zeros((66, 2)))


def test_mirror_is_an_involution_and_maps_the_mean_shape_to_itself():
    perm = np.array(layout.MIRROR68)
    np.testing.assert_array_equal(perm[perm], np.arange(68))
    mean = layout.mean_shape68()
    np.testing.assert_allclose(layout.mirror68(mean, width=1.0), mean, atol=1e-6)


@pytest.mark.skipif(not os.path.exists(PERM_FILE), reason="shared data not available")
def test_mirror_matches_the_shared_permutation():
    with open(PERM_FILE) as fh:
        perm = [int(v) for v in fh.read().split(",")]
    assert tuple(perm) == layout.MIRROR68


def test_interocular_and_hull():
    mean = layout.mean_shape68() * 100 + 200
    assert layout.interocular(mean) == pytest.approx(100.0)
    hull = layout.face_hull(mean)
    assert 8 <= len(hull) <= 30
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    assert area > 100 * 100  # a face of 100 px eye distance covers well over 1e4 px^2
    assert layout.face_hull(np.full((68, 2), np.nan)).shape == (0, 2)


def test_similarity_fit_recovers_a_known_transform():
    rng = np.random.default_rng(1)
    src = rng.uniform(0, 100, size=(20, 2))
    m = similarity_from_params(1.3, 0.2, 5.0, -7.0)
    dst = apply_similarity(m, src)
    dst[3] = np.nan  # ignored
    fit = fit_similarity(src, dst)
    np.testing.assert_allclose(fit, m, atol=1e-9)
    s, a, tx, ty = similarity_params(fit)
    assert (s, a) == pytest.approx((1.3, 0.2))
    np.testing.assert_allclose(apply_similarity(invert(m), dst[:3]), src[:3], atol=1e-9)
