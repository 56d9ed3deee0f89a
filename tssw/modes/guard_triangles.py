"""The fold guard's triangle checks: neighbouring landmarks never cross.

On a triangulation of the points ``S`` and the fixed ring around the face,
:func:`triangle_limit` finds the largest scale of the displacement ``P - S`` keeping every
well-shaped triangle's area ratio in ``[lo, 1 / lo]`` (exactly: the area is quadratic in the
scale) and :func:`max_gradient` the largest piecewise-linear gradient of the displacement (the
guard's fast path). :func:`clip_triangles` gives one triangulation per clip, so the checks are
continuous in the points. Arrays are ``(K, 2)`` float64 ``(x, y)`` pixels. Used by
:mod:`tssw.modes.guard`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

#: Triangle area ratio bound (the guard's check 1).
TRI_MIN = 0.1
#: Triangles of quality (4 sqrt(3) area / sum of squared edges, 1 for equilateral) below
#: this are left out of the triangle check.
SLIVER = 0.15
#: Rows of the inner lips (68-point layout), left out of the clip's fixed triangulation.
INNER_LIPS = list(range(60, 68))


def _tri_areas(pts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    e1, e2 = b - a, c - a
    return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def checked_triangles(src: np.ndarray, n_points: int, fixed: np.ndarray | None) -> np.ndarray:
    """Checked triangles (M, 3) of ``src`` = the ``n_points`` points then the ring.

    ``fixed`` (None: per-frame Delaunay with slivers left out) is a clip's own
    triangulation of the points (:meth:`FoldGuard.reset`): the same triangles in every
    frame, so the check is continuous in the points. The triangles that touch the ring are
    still the frame's Delaunay ones; a fixed triangle degenerate in this very frame
    (quality below ``SLIVER / 3``) is skipped, its area ratio meaning nothing.
    """
    tri = Delaunay(src).simplices
    if fixed is not None:
        tri = np.vstack([fixed, tri[(tri >= n_points).any(axis=1)]])
    a0 = _tri_areas(src, tri)
    edges2 = sum(((src[tri[:, i]] - src[tri[:, (i + 1) % 3]]) ** 2).sum(1) for i in range(3))
    quality = 2 * np.sqrt(3) * np.abs(a0) / np.maximum(edges2, 1e-12)
    keep = (quality > (SLIVER if fixed is None else SLIVER / 3)) & (np.abs(a0) > 1e-9)
    return tri[keep]


def triangle_limit(
    S: np.ndarray, P: np.ndarray, ring: np.ndarray, lo: float = TRI_MIN, tri=None, checked=None
) -> float:
    """Largest ``s`` in [0, 1] keeping every triangle's area ratio in ``[lo, 1/lo]``.

    Parameters
    ----------
    S, P : (K, 2) finite source points and targets.
    ring : (R, 2) fixed points (zero displacement) around the face.
    tri : (M, 3) int rows of ``S``, or None: the triangles checked (see :func:`checked_triangles`).
    checked : (M, 3) int rows of ``S`` and the ring: the checked triangles already found
        by :func:`checked_triangles` (``tri`` is then not used).
    """
    src = np.vstack([S, ring])
    d = np.vstack([P - S, np.zeros_like(ring)])
    if not np.abs(d).max() > 0:
        return 1.0
    # Slivers (e.g. a closed mouth's inner lips) flip under any motion without the smooth
    # field folding: only well-shaped triangles are checked.
    tri = checked_triangles(src, len(S), tri) if checked is None else checked
    a0 = _tri_areas(src, tri)
    p0, p1, p2 = (src[tri[:, i]] for i in range(3))
    f0, f1, f2 = (d[tri[:, i]] for i in range(3))
    e1, e2, g1, g2 = p1 - p0, p2 - p0, f1 - f0, f2 - f0

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    # area(s) / area(0) = 1 + b s + c s^2
    b = (cross(e1, g2) + cross(g1, e2)) / a0
    c = cross(g1, g2) / a0
    best = 1.0
    for k in (lo, 1.0 / lo):
        # c s^2 + b s + (1 - k) = 0: the first root in (0, 1]
        cc, bb, kk = c, b, 1.0 - k
        lin = np.abs(cc) < 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            r_lin = np.where(lin & (np.abs(bb) > 1e-12), -kk / bb, np.inf)
            disc = bb**2 - 4 * cc * kk
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            r1 = (-bb - sq) / (2 * cc)
            r2 = (-bb + sq) / (2 * cc)
        roots = np.stack([r_lin, np.where(lin, np.inf, r1), np.where(lin, np.inf, r2)])
        roots = np.where(np.isfinite(roots) & (roots > 0), roots, np.inf)
        best = min(best, float(roots.min()))
    return best


def max_gradient(S: np.ndarray, P: np.ndarray, ring: np.ndarray, tri=None, checked=None) -> float:
    """Largest spectral norm of the piecewise-linear gradient of ``P - S`` over the
    checked triangles (:func:`checked_triangles`) of ``S`` and the fixed ``ring`` (zero
    displacement)."""
    src = np.vstack([S, ring])
    d = np.vstack([P - S, np.zeros_like(ring)])
    tri = checked_triangles(src, len(S), tri) if checked is None else checked
    if not len(tri):
        return np.inf
    E = np.stack([src[tri[:, 1]] - src[tri[:, 0]], src[tri[:, 2]] - src[tri[:, 0]]], -1)
    F = np.stack([d[tri[:, 1]] - d[tri[:, 0]], d[tri[:, 2]] - d[tri[:, 0]]], -1)
    G = F @ np.linalg.inv(E)  # (n, 2, 2): d(displacement)/d(position) per triangle
    return float(np.linalg.norm(G, ord=2, axis=(1, 2)).max())


def clip_triangles(clip, rows: np.ndarray) -> np.ndarray | None:
    """One triangulation (M, 3) of the clip's points ``rows`` (indices into those rows).

    Delaunay of the clip's median face (every face frame's points taken to the first's
    by the similarity of the stable points, at most 200 frames sampled), slivers left
    out. None when the clip has no face.
    """
    from tssw.modes import pose

    face = np.flatnonzero(clip.has_face())
    if not len(face):
        return None
    pick = face[np.linspace(0, len(face) - 1, min(len(face), 200)).round().astype(int)]
    ref = clip.control_points(int(pick[0]))
    shapes = []
    for u in pick:
        Q = clip.control_points(int(u))
        if np.isfinite(Q[rows]).all():
            A = pose.fit_similarity(Q[pose.STABLE68], ref[pose.STABLE68])
            shapes.append(pose.apply(A, Q[rows]))
    if not shapes:
        return None
    med = np.median(np.stack(shapes), axis=0)
    tri = Delaunay(med).simplices
    a0 = _tri_areas(med, tri)
    edges2 = sum(((med[tri[:, i]] - med[tri[:, (i + 1) % 3]]) ** 2).sum(1) for i in range(3))
    keep = 2 * np.sqrt(3) * np.abs(a0) > SLIVER * edges2
    # The inner lips of a closed mouth are one line pressed together: their crossing is
    # invisible and the field's own check still holds there. On a photo animated with
    # known motion such a triangle limited a beauty edit to 76% median (the true points,
    # whose mouth triangulates otherwise: 92%).
    inner = np.isin(np.asarray(rows), INNER_LIPS)
    return tri[keep & ~inner[tri].all(axis=1)]
