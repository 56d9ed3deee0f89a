"""Expression manipulation (paper Sec. 5.4): scale the mouth and chin motion by ``c``.

Each frame is normalized for pose by the similarity that takes its stable points (eye
corners, nose) onto the neutral frame's; there the lips' and chin's displacement from the
neutral frame is multiplied by ``c`` and the result is mapped back. ``c > 1`` exaggerates,
``c < 1`` neutralizes, ``c = 1`` returns the input points unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tssw.modes import guard, pose
from tssw.modes.base import Clip, GeometricMode, check_range, neutral_shape

C_MIN, C_MAX = 0.0, 3.0

# How much of the factor each point gets: the lips and the chin fully, the jaw tapering
# off towards the ears so the face outline bends smoothly instead of kinking at one point.
_WEIGHT = np.zeros(68)
_WEIGHT[pose.MOUTH] = 1.0
_WEIGHT[[6, 7, 8, 9, 10]] = 1.0
_WEIGHT[[5, 11]] = 0.6
_WEIGHT[[4, 12]] = 0.25


@dataclass(frozen=True)
class ExpressionParams:
    """Parameters of the expression mode.

    c : manipulation factor in (0, 3]; 1 leaves the face unchanged.
    neutral : video frame index of the neutral reference, or None to find it.
    """

    c: float = 1.3
    neutral: int | None = None

    def __post_init__(self):
        check_range("c", self.c, C_MIN, C_MAX, lo_open=True)
        if self.neutral is not None and int(self.neutral) < 0:
            raise ValueError(f"neutral must be a frame index >= 0, got {self.neutral}")


def scale_expression(Q68: np.ndarray, neutral68: np.ndarray, c: float) -> np.ndarray:
    """Edited 68 points of one frame.

    Parameters
    ----------
    Q68 : (68, 2) this frame's points (x, y) pixels.
    neutral68 : (68, 2) the neutral frame's points.
    c : factor; the mouth and chin offsets from neutral (in the neutral frame's pose) are
        multiplied by ``1 + (c - 1) * weight``.

    Returns
    -------
    (68, 2) float64; exactly ``Q68`` when ``c == 1``.
    """
    Q68 = np.asarray(Q68, dtype=np.float64)
    if c == 1.0:
        return Q68.copy()
    to_neutral = pose.fit_similarity(Q68[pose.STABLE68], neutral68[pose.STABLE68])
    offset = pose.apply(to_neutral, Q68) - neutral68
    extra = offset * ((c - 1.0) * _WEIGHT)[:, None]
    # Back in the frame's own pose the extra offset is scaled and rotated by the inverse.
    return Q68 + pose.apply_linear(pose.invert(to_neutral), extra)


class ExpressionMode(GeometricMode):
    """Exaggerate (c > 1) or neutralize (c < 1) the mouth and chin through the clip."""

    name = "expression"

    def __init__(self, params: ExpressionParams | None = None):
        self.params = params or ExpressionParams()
        self.guard = guard.FoldGuard()

    def prepare(self, clip: Clip) -> None:
        super().prepare(clip)
        self.guard.reset(clip, self.edit)
        self.neutral, self.neutral68 = neutral_shape(clip, self.params.neutral)

    def edit(self, t: int, Q: np.ndarray) -> np.ndarray:
        """The unguarded targets of frame ``t`` (rows of ``Q``)."""
        P = np.array(Q, dtype=np.float64)
        if np.isfinite(Q[:68]).all():
            P[:68] = scale_expression(Q[:68], self.neutral68, self.params.c)
        return P

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        if not np.isfinite(Q[:68]).all():
            return np.array(Q, dtype=np.float64)
        return self.guard.limit(t, Q, self.edit(t, Q))

    def report(self) -> dict:
        """What the fold guard did (:mod:`tssw.modes.guard`)."""
        return self.guard.report()
