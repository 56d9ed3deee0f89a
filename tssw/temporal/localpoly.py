"""Zero-phase smoothing of sampled tracks by robust local polynomial regression.

Each sample ``x[t]`` is replaced by the value at ``t`` of a polynomial (degree 2 by default)
fitted by weighted least squares to the samples within ``3 * bandwidth`` frames, with
Gaussian weights in time. The fit is centred on ``t``, so a track that moves at constant
velocity or acceleration is followed with no lag, including at the ends of a run, where a
centred Gaussian filter would bend the track towards standing still. Per-sample weights
(e.g. landmark confidence) enter the fit; a sample of weight 0 is interpolated from its
neighbours. Robustness iterations (Cleveland's LOWESS bisquare on each point's residual)
keep a sudden change, such as a mouth snapping open, from being smeared over the window
(no ghost of the old shape, no overshoot of the new one).
"""

from __future__ import annotations

import numpy as np

_CHUNK = 256


def smooth_track(
    x: np.ndarray,
    bandwidth: float,
    weights: np.ndarray | None = None,
    degree: int = 2,
    robust_iterations: int = 1,
    edge_ratio: float = 3.0,
) -> np.ndarray:
    """Smooth one run of consecutive samples along axis 0.

    Parameters
    ----------
    x : ndarray, shape (T, P, C)
        ``T`` frames of ``P`` points with ``C`` coordinates each (a point's coordinates share
        one weight). NaN samples are treated as weight 0.
    bandwidth : float
        Gaussian sigma of the time weights, in frames. 0 returns ``x`` (weight-0 samples
        filled by interpolation).
    weights : ndarray, shape (T, P), optional
        Sample weights >= 0 (default 1).
    degree : {0, 1, 2}
        Local polynomial degree of the centred fit; where a sample has too little support
        on both sides the fit falls back to a lower degree.
    robust_iterations : int
        LOWESS bisquare passes against isolated outliers (a one-frame detector glitch).
    edge_ratio : float
        Edge preservation: where the centred fit's weighted residual exceeds ``edge_ratio``
        times the point's noise variance (estimated from the whole run) and a one-sided
        (past-only or future-only, linear) fit explains the window at least twice as well,
        the one-sided fit is used. A step (a mouth snapping open, a quick turn) is then kept
        sharp instead of being spread over the window; on smooth motion the centred fit
        stays. ``inf`` disables it.

    Returns
    -------
    ndarray, shape (T, P, C): the smoothed run. Samples with no support within the window
    are linearly interpolated in time from the nearest supported ones (held at the ends);
    a point never supported stays NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3:
        raise ValueError(f"x must be (T, P, C), got shape {x.shape}")
    T, P, _ = x.shape
    w = np.ones((T, P)) if weights is None else np.asarray(weights, dtype=np.float64).copy()
    if w.shape != (T, P):
        raise ValueError(f"weights must be {(T, P)}, got {w.shape}")
    finite = np.isfinite(x).all(axis=2)
    w = np.where(finite & np.isfinite(w), np.clip(w, 0.0, None), 0.0)
    xf = np.where(finite[..., None], x, 0.0)
    if bandwidth <= 0 or T < 3:
        return _fill(np.where((w > 0)[..., None], x, np.nan))
    radius = max(1, int(np.ceil(3.0 * bandwidth)))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / bandwidth) ** 2)
    out, _ = _fit(xf, w, kernel, radius, degree, None, np.inf)
    for _ in range(robust_iterations):
        r = np.where(w > 0, np.linalg.norm(x - out, axis=2), np.nan)
        with np.errstate(all="ignore"):
            scale = 6.0 * np.nanmedian(r, axis=0)  # per point, as LOWESS
        scale = np.where(np.isfinite(scale) & (scale > 0), scale, np.inf)
        u = np.nan_to_num(r / scale, nan=1.0)
        w = w * np.where(u < 1, (1 - u**2) ** 2, 0.0)
        out, _ = _fit(xf, w, kernel, radius, degree, None, np.inf)
    if np.isfinite(edge_ratio):
        r2 = np.where(w > 0, np.sum((x - out) ** 2, axis=2), np.nan)
        with np.errstate(all="ignore"):
            # per-coordinate variance from the Rayleigh median, times C for the summed residual
            noise = x.shape[2] * (np.nanmedian(np.sqrt(r2), axis=0) / 1.1774) ** 2
        noise = np.where(np.isfinite(noise) & (noise > 0), noise, np.inf)
        out, _ = _fit(xf, w, kernel, radius, degree, noise, edge_ratio)
    return _fill(out)


def _fit(x, w, kernel, radius, degree, noise, edge_ratio):
    """Local polynomial value at each frame: ((T, P, C), used_side (T, P) in {-1, 0, 1})."""
    T, P, C = x.shape
    pad_x = np.zeros((T + 2 * radius, P, C))
    pad_x[radius : radius + T] = x
    pad_w = np.zeros((T + 2 * radius, P))
    pad_w[radius : radius + T] = w
    u = np.arange(-radius, radius + 1, dtype=np.float64)
    out = np.full((T, P, C), np.nan)
    side = np.zeros((T, P), np.int8)
    for start in range(0, T, _CHUNK):
        stop = min(T, start + _CHUNK)
        idx = np.arange(start, stop)[:, None] + np.arange(2 * radius + 1)[None, :]
        xs = pad_x[idx]  # (n, U, P, C)
        ws = pad_w[idx]  # (n, U, P)
        val, rss = _local(xs, ws * kernel[None, :, None], u, degree, radius)
        if noise is not None:
            edge = rss > edge_ratio * noise[None, :]
            if edge.any():
                best = rss.copy()
                for sgn, mask in ((-1, u <= 0), (1, u >= 0)):
                    k = kernel * mask
                    v, r = _local(xs, ws * k[None, :, None], u, min(degree, 1), radius)
                    better = edge & (r < 0.5 * best)
                    val[better] = v[better]
                    best = np.where(better, r, best)
                    side[start:stop][better] = sgn
        out[start:stop] = val
    return out, side


def _local(xs, kw, u, degree, radius):
    """Weighted polynomial fit per window: value at offset 0 and weighted mean residual^2."""
    mom = [np.einsum("nup,u->np", kw, u**j) for j in range(5)]
    rhs = [np.einsum("nup,nupc,u->npc", kw, xs, u**j) for j in range(3)]
    xx = np.einsum("nup,nupc,nupc->np", kw, xs, xs)
    m0 = mom[0]
    n, P = m0.shape
    C = xs.shape[3]
    coef = np.zeros((n, P, 3, C))
    done = np.zeros((n, P), bool)
    eps = 1e-9
    safe0 = np.maximum(m0, eps)
    if degree >= 2:
        M = np.stack([np.stack([mom[i + j] for j in range(3)], -1) for i in range(3)], -2)
        det = np.linalg.det(M)
        ok = (m0 > eps) & (np.abs(det) > 1e-9 * safe0**3 * radius**6)
        if ok.any():
            coef[ok] = np.linalg.solve(M[ok], np.stack(rhs, -2)[ok])
            done |= ok
    if degree >= 1:
        det = mom[0] * mom[2] - mom[1] ** 2
        ok = ~done & (m0 > eps) & (det > 1e-4 * safe0**2)
        if ok.any():
            d = np.where(ok, det, 1.0)[..., None]
            c0 = (mom[2][..., None] * rhs[0] - mom[1][..., None] * rhs[1]) / d
            c1 = (mom[0][..., None] * rhs[1] - mom[1][..., None] * rhs[0]) / d
            coef[..., 0, :] = np.where(ok[..., None], c0, coef[..., 0, :])
            coef[..., 1, :] = np.where(ok[..., None], c1, coef[..., 1, :])
            done |= ok
    ok = ~done & (m0 > eps)
    coef[..., 0, :] = np.where(ok[..., None], rhs[0] / safe0[..., None], coef[..., 0, :])
    supported = m0 > eps
    # sum w (x - c.u)^2 = xx - 2 c.rhs + c^T M c, summed over coordinates
    cr = sum(np.sum(coef[..., i, :] * rhs[i], axis=-1) for i in range(3))
    cmc = sum(
        mom[i + j] * np.sum(coef[..., i, :] * coef[..., j, :], axis=-1)
        for i in range(3)
        for j in range(3)
    )
    rss = np.maximum(xx - 2 * cr + cmc, 0.0) / safe0
    val = np.where(supported[..., None], coef[..., 0, :], np.nan)
    return val, np.where(supported, rss, np.inf)


def _fill(out):
    """Linearly interpolate NaN samples in time per point and coordinate (held at the ends)."""
    T, P, C = out.shape
    bad = ~np.isfinite(out).all(axis=2)
    if not bad.any():
        return out
    t = np.arange(T)
    for p in np.flatnonzero(bad.any(axis=0)):
        good = ~bad[:, p]
        if not good.any():
            continue
        for c in range(C):
            out[:, p, c] = np.interp(t, t[good], out[good, p, c])
    return out
