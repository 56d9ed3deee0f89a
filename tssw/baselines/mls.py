"""Moving least squares image deformation (Schaefer, McPhail and Warren 2006).

Similarity and rigid MLS in closed form, written with complex numbers: for a point ``v``
with weights ``w_i = 1 / |p_i - v|^(2a)``, the best similarity of the centred controls is
the complex scalar ``A = sum w_i q^_i conj(p^_i) / sum w_i |p^_i|^2``; rigid MLS uses
``A / |A|``; then ``f(v) = A (v - p*) + q*``.
"""

from __future__ import annotations

import numpy as np

from tssw.baselines._grid import coarse_points, upsample


def mls_points(p, q, v, kind="rigid", a=1.0):
    """MLS deformation of points ``v`` given control pairs ``p -> q``.

    Parameters
    ----------
    p, q : ndarray, shape (K, 2)
        Control points and where they go, ``(x, y)``.
    v : ndarray, shape (N, 2)
        Points to deform.
    kind : {"rigid", "similarity"}
    a : float
        Weight falloff exponent (Schaefer's alpha; 1 in the paper).

    Returns
    -------
    ndarray, shape (N, 2)
        ``f(v)``.
    """
    if kind not in ("rigid", "similarity"):
        raise ValueError(f"kind must be 'rigid' or 'similarity', got {kind!r}")
    pc = p[:, 0] + 1j * p[:, 1]
    qc = q[:, 0] + 1j * q[:, 1]
    vc = v[:, 0] + 1j * v[:, 1]
    out = np.empty(len(vc), complex)
    # Chunk so the (N, K) weight matrix stays a few MB.
    chunk = max(1, 2_000_000 // max(len(pc), 1))
    for s in range(0, len(vc), chunk):
        vv = vc[s : s + chunk, None]
        w = 1.0 / (np.abs(pc[None, :] - vv) ** (2 * a) + 1e-9)
        sw = w.sum(1, keepdims=True)
        ps = (w @ pc)[:, None] / sw
        qs = (w @ qc)[:, None] / sw
        ph = pc[None, :] - ps
        qh = qc[None, :] - qs
        num = np.sum(w * qh * np.conj(ph), axis=1)
        if kind == "similarity":
            A = num / np.maximum(np.sum(w * np.abs(ph) ** 2, axis=1), 1e-12)
        else:
            A = num / np.maximum(np.abs(num), 1e-12)
        out[s : s + chunk] = A * (vv[:, 0] - ps[:, 0]) + qs[:, 0]
    return np.c_[out.real, out.imag]


def mls_field(p, q, roi, kind="rigid", step=4):
    """Backward displacement ``f(v) - v`` over a ROI, sampled every ``step`` px.

    Parameters
    ----------
    p : ndarray, shape (K, 2)
        Control points in the output frame (the edited targets, plus anchors).
    q : ndarray, shape (K, 2)
        Where each samples the input (the detected landmarks; anchors map to themselves,
        which keeps the background still: MLS weights are global, so without anchors
        every pixel of the frame would move).
    roi : (x0, y0, x1, y1)

    Returns
    -------
    ndarray, float32, shape (2, y1 - y0, x1 - x0)
    """
    xs, ys, v = coarse_points(roi, step)
    f = mls_points(np.asarray(p, float), np.asarray(q, float), v, kind=kind)
    return upsample(f - v, xs, ys, roi, step)
