"""The iBUG-68 landmark layout, the paper's 66 points, and small geometric helpers.

Index conventions (0-based, iBUG/300-W order; "right" and "left" are the subject's, so the
subject's right eye ``RIGHT_EYE`` appears on the image's left in a frontal photo)::

    JAW         0-16   right ear to left ear along the chin
    RIGHT_BROW 17-21   LEFT_BROW 22-26
    NOSE_BRIDGE 27-30  NOSE_LOWER 31-35 (31, 35 the wings, 33 under the tip)
    RIGHT_EYE  36-41   (36 outer corner, 39 inner corner)
    LEFT_EYE   42-47   (42 inner corner, 45 outer corner)
    OUTER_LIPS 48-59   (48, 54 the mouth corners)
    INNER_LIPS 60-67   (60, 64 the inner mouth corners)

The paper's 66 points are iBUG 68 without the inner mouth corners 60 and 64. ``TO66`` and
the pair ``to66`` / ``to68`` are the one mapping between the two layouts used everywhere.
Points are ``(..., K, 2)`` float arrays of ``(x, y)`` pixels; NaN marks a missing point.
"""

from __future__ import annotations

import cv2
import numpy as np

N68 = 68
N66 = 66

JAW = tuple(range(0, 17))
RIGHT_BROW = tuple(range(17, 22))
LEFT_BROW = tuple(range(22, 27))
BROWS = RIGHT_BROW + LEFT_BROW
NOSE_BRIDGE = tuple(range(27, 31))
NOSE_LOWER = tuple(range(31, 36))
NOSE = NOSE_BRIDGE + NOSE_LOWER
RIGHT_EYE = tuple(range(36, 42))
LEFT_EYE = tuple(range(42, 48))
EYES = RIGHT_EYE + LEFT_EYE
OUTER_LIPS = tuple(range(48, 60))
INNER_LIPS = tuple(range(60, 68))
MOUTH = OUTER_LIPS + INNER_LIPS

#: Outer eye corners (36 right, 45 left): the normalizer of the normalized mean error.
OUTER_EYE_CORNERS = (36, 45)
INNER_EYE_CORNERS = (39, 42)
#: Points between the eyebrows: their midpoint is the paper's forehead anchor.
BROW_INNER = (21, 22)

#: Points that barely move with expression (four eye corners, nose bridge top and tip,
#: nose wings and the point under the tip): they carry the head's similarity motion.
STABLE = (36, 39, 42, 45, 27, 30, 31, 33, 35)

#: iBUG-68 indices kept in the paper's 66-point layout (68 minus 60 and 64), in order.
TO66 = tuple(i for i in range(N68) if i not in (60, 64))

#: Left-right mirror permutation: ``mirrored[i] = pts[MIRROR68[i]]`` after flipping x
#: (the same as ``shapes/ibug68_mirror_perm_0based.txt``).
MIRROR68 = (
    16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0,
    26, 25, 24, 23, 22, 21, 20, 19, 18, 17,
    27, 28, 29, 30, 35, 34, 33, 32, 31,
    45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40,
    54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55,
    64, 63, 62, 61, 60, 67, 66, 65,
)  # fmt: skip


def _check(pts: np.ndarray, k: int, name: str) -> np.ndarray:
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim < 2 or pts.shape[-2:] != (k, 2):
        raise ValueError(f"{name} must have shape (..., {k}, 2), got {pts.shape}")
    return pts


def to66(pts68: np.ndarray) -> np.ndarray:
    """Drop the inner mouth corners: ``(..., 68, 2) -> (..., 66, 2)`` (a copy)."""
    return _check(pts68, N68, "pts68")[..., TO66, :].copy()


def to68(pts66: np.ndarray, fill: str = "nan") -> np.ndarray:
    """Insert the inner mouth corners 60 and 64: ``(..., 66, 2) -> (..., 68, 2)``.

    Parameters
    ----------
    pts66 : (..., 66, 2) array
    fill : {"nan", "outer"}
        "nan" leaves 60 and 64 missing; "outer" puts them a quarter of the way from the
        outer mouth corner (48, 54) to the middle of its inner-lip neighbours (61/67, 63/65),
        where annotators put them on a closed or slightly open mouth.
    """
    pts66 = _check(pts66, N66, "pts66")
    out = np.full(pts66.shape[:-2] + (N68, 2), np.nan)
    out[..., TO66, :] = pts66
    if fill == "outer":
        for corner, outer, a, b in ((60, 48, 61, 67), (64, 54, 63, 65)):
            inner = 0.5 * (out[..., a, :] + out[..., b, :])
            out[..., corner, :] = out[..., outer, :] + 0.25 * (inner - out[..., outer, :])
    elif fill != "nan":
        raise ValueError(f"fill must be 'nan' or 'outer', got {fill!r}")
    return out


def mirror68(pts68: np.ndarray, width: float) -> np.ndarray:
    """The landmarks of the horizontally flipped image of ``width`` pixels."""
    pts = _check(pts68, N68, "pts68")[..., MIRROR68, :].copy()
    pts[..., 0] = (width - 1) - pts[..., 0]
    return pts


def interocular(pts68: np.ndarray) -> np.ndarray | float:
    """Outer-eye-corner distance (points 36 and 45) in pixels; NaN where one is missing."""
    pts = _check(pts68, N68, "pts68")
    d = np.linalg.norm(pts[..., 45, :] - pts[..., 36, :], axis=-1)
    return float(d) if d.ndim == 0 else d


def face_hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull polygon of the finite points, ``(K, 2) -> (M, 2)`` float, counter-clockwise.

    Pass the 68 points (the hull follows jaw and brows) or the 68 stacked with the 7
    forehead points to include the forehead. Returns an empty ``(0, 2)`` array when fewer
    than three points are finite.
    """
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 3:
        return np.zeros((0, 2))
    hull = cv2.convexHull(pts.astype(np.float32), clockwise=False)
    return hull.reshape(-1, 2).astype(np.float64)


def mean_shape68() -> np.ndarray:
    """The reference mean shape: (68, 2), centred at 0, unit outer-eye-corner distance."""
    from tssw.landmarks._mean_shape import MEAN_SHAPE68

    return MEAN_SHAPE68.copy()
