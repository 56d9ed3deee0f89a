"""The fold guard's scale is temporally coherent: smooth in time, never above a frame's own
limit, and the same whatever order the frames are asked in (preview = export)."""

import numpy as np
import pytest

from tests.test_modes_shape import _clip, _face
from tssw.modes import make_mode


def _noisy_clip(n=40, sigma=0.7, seed=1):
    # the shipped annotated face on a slow sway with detector-like noise (~0.7 px)
    rng = np.random.default_rng(seed)
    return _clip([_face(shift=(3 * np.sin(t / 6), 0)) + rng.normal(0, sigma, (68, 2))
                  for t in range(n)])  # fmt: skip


@pytest.mark.parametrize("values", [{"lips": -1.0}, {"smile": 1.0}])
def test_guard_scale_is_smooth_and_never_above_a_frames_own_limit(values):
    clip = _noisy_clip()
    mode = make_mode("shape", **values)
    mode.prepare(clip)
    for t in range(clip.n_frames):
        mode.targets(t, clip.control_points(t))
    raw = np.array([mode.guard.raw[t][0] for t in range(clip.n_frames)])
    applied = np.array([mode.guard.scales[t][0] for t in range(clip.n_frames)])
    assert raw.min() < 0.9  # the setting does bind the guard on this clip
    assert (applied <= raw + 1e-12).all()
    # the per-frame decision flips with the noise; the applied one changes slowly
    assert np.sqrt(np.mean(np.diff(applied) ** 2)) < 0.25 * np.sqrt(np.mean(np.diff(raw) ** 2))
    assert mode.report()["guard_limited"] > 0


def test_guard_result_does_not_depend_on_the_order_frames_are_asked():
    clip = _noisy_clip(n=30)
    forward = make_mode("shape", lips=-1.0)
    forward.prepare(clip)
    a = [forward.targets(t, clip.control_points(t)) for t in range(clip.n_frames)]
    scrub = make_mode("shape", lips=-1.0)  # the editor jumps around the timeline
    scrub.prepare(clip)
    order = np.random.default_rng(3).permutation(clip.n_frames)
    b = {int(t): scrub.targets(int(t), clip.control_points(int(t))) for t in order}
    for t in range(clip.n_frames):
        assert np.array_equal(a[t], b[t]), t
