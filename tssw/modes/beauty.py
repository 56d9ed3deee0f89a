"""Facial attractiveness enhancement (paper Sec. 5.1): the kernel method.

1. The clip's neutral frame is normalized to the eye frame (interocular distance 1) and its
   distance vector ``v`` taken over the Delaunay edges of the training mean shape.
2. Its ``k`` nearest training faces (same sex) get weights ``w_j = b_j exp(-|v - V_j|^2 /
   sigma^2)`` (``b_j`` the rating); the target distances are ``sum w_j V_j / sum w_j``. The
   next few neighbours fade out smoothly instead of a hard cut at ``k``, so the target is
   continuous in the face (see :meth:`BeautyModel.target_distances`).
3. Levenberg-Marquardt finds the points whose edge lengths match the target distances,
   starting from (and weakly held to) the neutral shape.
4. The neutral-frame edit ``target - neutral`` is carried to every frame by the similarity
   from the neutral frame's stable points to the frame's, added to the frame's own points,
   so the frame's expression survives: ``P_t = Q_t + strength * pose_t(target - neutral)``.

``sigma`` is in interocular units; its default 0.3 is about the median distance of a
bundled face to its 5 nearest neighbours (0.29 to 0.32), so the kernel ranks neighbours
instead of giving one all the weight. The paper's sigma = 5 is in its own (unstated) units.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from tssw.modes import beauty_set, guard, pose
from tssw.modes.base import Clip, GeometricMode, check_range, neutral_shape
from tssw.modes.shape import ShapeEdit, ShapeParams

# Weight of the pull back to the original points in the LM fit: it removes the free
# rotation and translation of a distance-only fit and keeps the face the same person.
_ANCHOR = 0.05


@dataclass(frozen=True)
class BeautyParams:
    """Parameters of the beauty mode.

    strength : in [0, 1]; 0 no change, 1 the full kernel target.
    sex : "F" or "M" (the training subset), or "any".
    k : number of nearest training faces (the paper: 5).
    sigma : kernel width in interocular units.
    training_set : path to a shapes .npz (None: the bundled SCUT set).
    neutral : video frame index of the neutral frame, or None to find it.
    shape : named shape controls applied on top of the learned target, a dict of
        :data:`tssw.modes.shape.CONTROL_NAMES` to values in [-1, 1] (None: none).
    """

    strength: float = 1.0
    sex: str = "F"
    k: int = 5
    sigma: float = 0.3
    training_set: str | Path | None = None
    neutral: int | None = None
    shape: dict | None = None

    def __post_init__(self):
        ShapeParams.from_dict(self.shape)  # validates the names and ranges
        check_range("strength", self.strength, 0.0, 1.0)
        check_range("sigma", self.sigma, 0.0, 100.0, lo_open=True)
        if self.sex not in ("F", "M", "any"):
            raise ValueError(f"sex must be 'F', 'M' or 'any', got {self.sex!r}")
        if not 1 <= int(self.k) <= 100:
            raise ValueError(f"k must be in [1, 100], got {self.k}")


class BeautyModel:
    """The kernel beautifier on normalized shapes (no video involved).

    Parameters
    ----------
    training : beauty_set.TrainingSet, already restricted to one sex if wanted.
    k, sigma : see BeautyParams.
    """

    def __init__(self, training: beauty_set.TrainingSet, k: int = 5, sigma: float = 0.3):
        self.training = training
        self.k = min(int(k), len(training.scores))
        self.sigma = float(sigma)
        self.edges = beauty_set.delaunay_edges(training.shapes.mean(axis=0))
        self.V = beauty_set.distance_vectors(training.shapes, self.edges)
        self.tree = cKDTree(self.V)

    def target_distances(self, v: np.ndarray) -> np.ndarray:
        """Kernel-weighted mean (E,) of the training distance vectors nearest ``v`` (E,).

        The ``k`` nearest faces carry the paper's weights ``b_j exp(-|v - V_j|^2 / sigma^2)``;
        the next ``max(k, 2)`` fade out (a smoothstep from the ``k``-th neighbour's distance to
        the last one's), so the target is a continuous function of ``v``. With a hard cut at
        ``k`` two training faces trading places at the boundary moved the target by up to
        3 px of a 260 px face for a 0.25 px change of the input points (a detector's noise).
        """
        pool = min(self.k + max(self.k, 2), len(self.training.scores))
        d, j = self.tree.query(v, k=pool)
        d, j = np.atleast_1d(d), np.atleast_1d(j)
        k = min(self.k, len(d))
        fade = np.ones(len(d))
        if len(d) > k:
            span = d[-1] - d[k - 1]
            x = np.clip((d[-1] - d) / span, 0.0, 1.0) if span > 1e-12 else (d <= d[k - 1]) * 1.0
            fade = x * x * (3.0 - 2.0 * x)
        # Subtract the nearest distance inside the exponent: it cancels in the normalized
        # mean and keeps the weights from all underflowing to 0 for an unusual face.
        w = self.training.scores[j] * np.exp(-(d**2 - d.min() ** 2) / self.sigma**2) * fade
        return (w[:, None] * self.V[j]).sum(axis=0) / w.sum()

    def beautify(self, shape68: np.ndarray) -> np.ndarray:
        """Beautified version (68, 2) of one normalized shape (68, 2).

        The LM fit runs on the paper's 66 points; the two inner mouth corners follow the
        outer ones. The result is rigidly aligned back onto the input (rotation and translation:
        a change of size relative to the eye distance is part of the edit).
        """
        p0 = np.asarray(shape68, dtype=np.float64)
        target = self.target_distances(beauty_set.distance_vectors(p0, self.edges))
        idx = pose.TO66
        pos = {v: i for i, v in enumerate(idx)}
        a = np.array([pos[i] for i in self.edges[:, 0]])
        b = np.array([pos[i] for i in self.edges[:, 1]])
        x0 = p0[idx]

        def residual(x):
            p = x.reshape(-1, 2)
            length = np.linalg.norm(p[a] - p[b], axis=1)
            return np.concatenate([length - target, _ANCHOR * (x - x0.ravel())])

        def jacobian(x):
            p = x.reshape(-1, 2)
            diff = p[a] - p[b]
            u = diff / np.maximum(np.linalg.norm(diff, axis=1), 1e-12)[:, None]
            J = np.zeros((len(a), x.size))
            rows = np.arange(len(a))
            J[rows, 2 * a], J[rows, 2 * a + 1] = u[:, 0], u[:, 1]
            J[rows, 2 * b], J[rows, 2 * b + 1] = -u[:, 0], -u[:, 1]
            return np.vstack([J, _ANCHOR * np.eye(x.size)])

        sol = least_squares(residual, x0.ravel(), jac=jacobian, method="lm")
        new66 = sol.x.reshape(-1, 2)
        new66 = pose.apply(pose.fit_rigid(new66, x0), new66)
        out = p0.copy()
        out[idx] = new66
        out[60] = p0[60] + (out[48] - p0[48])
        out[64] = p0[64] + (out[54] - p0[54])
        return out


class BeautyMode(GeometricMode):
    """Move every frame's face towards the kernel target found for the neutral frame.

    The named shape controls (``params.shape``) move the result further, and the fold
    guard limits the sum (``report()``: :mod:`tssw.modes.guard`).
    """

    name = "beauty"

    def __init__(self, params: BeautyParams | None = None):
        self.params = params or BeautyParams()
        ts = beauty_set.load(self.params.training_set).for_sex(self.params.sex)
        self.model = BeautyModel(ts, self.params.k, self.params.sigma)
        self.shape_edit = ShapeEdit(ShapeParams.from_dict(self.params.shape))
        self.guard = guard.FoldGuard()

    def prepare(self, clip: Clip) -> None:
        super().prepare(clip)
        self.shape_edit.prepare(clip)
        self.guard.reset(clip, self.edit)
        self.neutral, self.neutral68 = neutral_shape(clip, self.params.neutral)
        norm = beauty_set.normalize(self.neutral68)
        # The similarity taking the neutral frame's pixels to its normalized shape.
        to_norm = pose.fit_similarity(self.neutral68, norm)
        self.delta_norm = self.model.beautify(norm) - norm
        self.delta_neutral = pose.apply_linear(pose.invert(to_norm), self.delta_norm)

    def edit(self, t: int, Q: np.ndarray) -> np.ndarray:
        """The unguarded targets of frame ``t`` (rows of ``Q``)."""
        P = np.array(Q, dtype=np.float64)
        if not np.isfinite(Q[:68]).all():
            return P
        if self.params.strength > 0.0:
            to_frame = pose.fit_similarity(self.neutral68[pose.STABLE68], Q[pose.STABLE68])
            P[:68] += self.params.strength * pose.apply_linear(to_frame, self.delta_neutral)
        return self.shape_edit.apply(t, P)

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        if not np.isfinite(Q[:68]).all():
            return np.array(Q, dtype=np.float64)
        return self.guard.limit(t, Q, self.edit(t, Q))

    def report(self) -> dict:
        return self.guard.report()
