"""Zero-phase smoothing of sampled tracks by robust local polynomial regression.

Each sample ``x[t]`` is replaced by the value at ``t`` of a polynomial (degree 2 by default)
fitted by weighted least squares to the samples within ``3 * bandwidth`` frames, with
Gaussian weights in time. The fit is centred on ``t``, so a track that moves at constant
velocity or acceleration is followed with no lag, including at the ends of a run, where a
centred Gaussian filter would bend the track towards standing still. Per-sample weights
(e.g. landmark confidence) enter the fit; a sample of weight 0 is interpolated from its
neighbours, and a one-frame outlier is rejected (LOWESS-style residual test).

:func:`smooth_track_adaptive` picks the bandwidth per frame and point (LPA-ICI): wide where
the track is steady, narrow where it turns or jumps (a quick head turn, a mouth snapping
open), so neither lag nor overshoot follows a sudden change.

The fit is linear in the samples: for each frame and weight pattern it is an *equivalent
kernel* ``l[t, u]`` applied to the samples ``x[t + u]``. Points that share their weights
(the usual case: a frame's points are all present or all missing) share the kernel, so the
cost is one small solve per frame and pattern plus one correlation per coordinate.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

_EPS = 1e-9


def _equivalent_kernels(w: np.ndarray, h: float, degree: int):
    """Equivalent kernels of the local polynomial fit for one weight pattern.

    Parameters
    ----------
    w : (T,) sample weights.
    h : Gaussian sigma in frames.
    degree : highest degree tried (falls back where the window lacks support).

    Returns
    -------
    L : (T, U) kernel, ``value[t] = sum_u L[t, u] x[t - R + u]``; rows of 0 where unsupported.
    var : (T,) variance factor of the value for unit-variance white noise (inf unsupported).
    radius : R.
    """
    T = len(w)
    radius = max(1, int(np.ceil(3.0 * h)))
    u = np.arange(-radius, radius + 1, dtype=np.float64)
    kernel = np.exp(-0.5 * (u / h) ** 2)
    pad = np.zeros(T + 2 * radius)
    pad[radius : radius + T] = w
    ws = sliding_window_view(pad, 2 * radius + 1)  # (T, U)
    kw = ws * kernel[None, :]
    v = u / radius  # offsets scaled to [-1, 1] keep the small systems well conditioned
    pw = np.stack([v**j for j in range(5)])  # (5, U)
    mom = kw @ pw.T  # (T, 5)
    m0 = mom[:, 0]
    g = np.zeros((T, 3))
    done = np.zeros(T, bool)
    for k in range(min(degree, 2) + 1, 0, -1):
        M = np.stack([np.stack([mom[:, i + j] for j in range(k)], -1) for i in range(k)], -2)
        live = ~done & (m0 > _EPS)
        if not live.any():
            break
        ok = np.zeros(T, bool)
        ok[live] = np.linalg.cond(M[live] / m0[live, None, None]) < 1e6
        if not ok.any():
            continue
        e0 = np.zeros((int(ok.sum()), k, 1))
        e0[:, 0, 0] = 1.0
        g[ok, :k] = np.linalg.solve(M[ok], e0)[..., 0]
        done |= ok
    L = kw * (g @ pw[:3])  # (T, U)
    # samples of weight w are taken to carry noise variance sigma^2 / w
    inv_w = np.where(ws > 0, 1.0 / np.maximum(ws, _EPS), 0.0)
    var = np.where(done, np.sum(L**2 * inv_w, axis=1), np.inf)
    return L, var, radius


def _grouped_fit(x: np.ndarray, w: np.ndarray, h: float, degree: int):
    """Local polynomial values (T, P, C) (NaN unsupported) and variance factors (T, P)."""
    T, P, C = x.shape
    val = np.full((T, P, C), np.nan)
    var = np.full((T, P), np.inf)
    xf = np.where(np.isfinite(x), x, 0.0)
    groups: dict[bytes, list[int]] = {}
    for p in range(P):
        groups.setdefault(np.ascontiguousarray(w[:, p]).tobytes(), []).append(p)
    for members in groups.values():
        members = np.array(members)
        col = w[:, members[0]]
        L, v, radius = _equivalent_kernels(col, h, degree)
        pad = np.zeros((T + 2 * radius, len(members) * C))
        pad[radius : radius + T] = xf[:, members].reshape(T, -1)
        win = sliding_window_view(pad, 2 * radius + 1, axis=0)  # (T, K, U)
        vals = np.einsum("tu,tku->tk", L, win).reshape(T, len(members), C)
        sup = np.isfinite(v)
        vals[~sup] = np.nan
        val[:, members] = vals
        var[:, members] = v[:, None]
    return val, var


def _clean_weights(x, weights):
    T, P, _ = x.shape
    w = np.ones((T, P)) if weights is None else np.asarray(weights, dtype=np.float64).copy()
    if w.shape != (T, P):
        raise ValueError(f"weights must be {(T, P)}, got {w.shape}")
    finite = np.isfinite(x).all(axis=2)
    return np.where(finite & np.isfinite(w), np.clip(w, 0.0, None), 0.0)


def _reject_outliers(x, w, h, degree, iterations):
    """Zero the weight of one-frame outliers: samples far from their 5-frame running median.

    A running median passes a monotone ramp (a fast turn) unchanged, so only isolated
    glitches stand out; "far" is 8 times the point's median deviation (``h`` and ``degree``
    are unused; kept for the call signature).
    """
    from scipy.ndimage import median_filter

    del h, degree
    if iterations <= 0 or len(x) < 5:
        return w
    xs = np.where((w > 0)[..., None], x, np.nan)
    filled = _fill(xs.copy())
    med = median_filter(filled, size=(5, 1, 1), mode="nearest")
    r = np.where(w > 0, np.linalg.norm(x - med, axis=2), np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        scale = 8.0 * np.nanmedian(r, axis=0)
    scale = _sigma_floor(x, np.where(np.isfinite(scale), scale, np.inf))
    bad = np.nan_to_num(r, nan=0.0) > scale[None, :]
    return np.where(bad, 0.0, w)


def smooth_track(
    x: np.ndarray,
    bandwidth: float,
    weights: np.ndarray | None = None,
    degree: int = 2,
    robust_iterations: int = 1,
) -> np.ndarray:
    """Smooth one run of consecutive samples along axis 0 with a fixed bandwidth.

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
        Local polynomial degree; where a sample has too little support on both sides the
        fit falls back to a lower degree.
    robust_iterations : int
        0 disables the rejection of one-frame outliers (a detector glitch).

    Returns
    -------
    ndarray, shape (T, P, C): the smoothed run. Samples with no support within the window
    are linearly interpolated in time from the nearest supported ones (held at the ends);
    a point never supported stays NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3:
        raise ValueError(f"x must be (T, P, C), got shape {x.shape}")
    w = _clean_weights(x, weights)
    if bandwidth <= 0 or len(x) < 3:
        return _fill(np.where((w > 0)[..., None], x, np.nan))
    w = _reject_outliers(x, w, bandwidth, degree, robust_iterations)
    out, _ = _grouped_fit(x, w, bandwidth, degree)
    out[w <= 0] = np.nan  # interpolated between smoothed neighbours, not extrapolated
    return _fill(out)


def noise_sigma(x: np.ndarray) -> np.ndarray:
    """Per-point noise standard deviation (per coordinate) of a (T, P, C) run, NaN = missing.

    From the median absolute second difference, which smooth motion barely affects (for
    white noise ``x[t+1] - 2 x[t] + x[t-1]`` has variance ``6 sigma^2``). Returns (P,).
    """
    x = np.asarray(x, dtype=np.float64)
    d = np.abs(x[2:] - 2 * x[1:-1] + x[:-2])  # NaN where any sample is missing
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(np.moveaxis(d, 1, 0).reshape(x.shape[1], -1), axis=1)
    sigma = med / (0.6745 * np.sqrt(6.0))
    return np.where(np.isfinite(sigma), sigma, 0.0)


def _sigma_floor(x, sigma):
    # exact (noise-free) tracks: a tiny floor keeps the intervals from all being empty
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        scale = np.nanmax(np.abs(np.where(np.isfinite(x), x, np.nan)), axis=(0, 2))
    floor = 1e-9 * np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
    return np.maximum(sigma, floor)


def smooth_track_adaptive(
    x: np.ndarray,
    bandwidths=(0.7, 1.05, 1.6, 2.4, 3.5, 5.3, 8.0),
    weights: np.ndarray | None = None,
    degree: int = 2,
    gamma: float = 2.0,
    robust_iterations: int = 1,
    median: int = 5,
) -> np.ndarray:
    """Smooth a (T, P, C) run with a bandwidth chosen per frame and point (LPA-ICI).

    For each frame the local polynomial estimate is computed at every bandwidth in
    ``bandwidths`` (ascending) together with its standard deviation (from the point's noise,
    :func:`noise_sigma`); the largest bandwidth whose confidence interval ``+- gamma * std``
    still intersects those of all smaller ones is kept (Katkovnik's intersection of
    confidence intervals rule). Where the track is steady the widest window wins (most noise
    removed); where it turns fast or jumps, the estimates of wide windows leave the narrow
    ones' intervals, so a narrow window is used there. With ``median`` > 0 the chosen index
    is also median-filtered over that many frames.

    Parameters
    ----------
    x : ndarray, shape (T, P, C)
    bandwidths : sequence of float
        Gaussian sigmas in frames, ascending.
    weights : ndarray, shape (T, P), optional
    degree : int
    gamma : float
        Width of the confidence intervals in standard deviations.
    robust_iterations : int
        0 disables the rejection of one-frame outliers.
    median : int
        Median filter length of the chosen bandwidth index (0: none).

    Returns
    -------
    ndarray, shape (T, P, C)
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3:
        raise ValueError(f"x must be (T, P, C), got shape {x.shape}")
    T, P, C = x.shape
    w = _clean_weights(x, weights)
    hs = [float(h) for h in bandwidths if h > 0]
    if T < 3 or not hs:
        return _fill(np.where((w > 0)[..., None], x, np.nan))
    w = _reject_outliers(x, w, hs[len(hs) // 2], degree, robust_iterations)
    xs = np.where((w > 0)[..., None], x, np.nan)
    sigma = _sigma_floor(xs, noise_sigma(xs))  # (P,)
    lo = np.full((T, P, C), -np.inf)
    hi = np.full((T, P, C), np.inf)
    choice = np.zeros((T, P), np.int64)
    alive = np.ones((T, P), bool)
    vals = []
    for b, h in enumerate(hs):
        v, var = _grouped_fit(x, w, h, degree)
        vals.append(v)
        s = gamma * (np.sqrt(var) * sigma[None, :])[..., None]
        ok_b = np.isfinite(v).all(axis=2)
        lo = np.where(ok_b[..., None], np.maximum(lo, v - s), lo)
        hi = np.where(ok_b[..., None], np.minimum(hi, v + s), hi)
        alive &= ok_b & (lo <= hi).all(axis=2)
        choice = np.where(alive, b, choice)
    if median and T >= median:
        from scipy.ndimage import median_filter

        # steadier switching: a lone frame does not change the bandwidth
        choice = median_filter(choice, size=(median, 1), mode="nearest")
    vals = np.stack(vals)  # (B, T, P, C)
    out = np.take_along_axis(vals, choice[None, ..., None].repeat(C, -1), 0)[0]
    bad = ~np.isfinite(out).all(axis=2)
    out[bad] = vals[-1][bad]  # the narrowest is unsupported there: the widest may reach
    # a sample without weight (missing, occluded, rejected) is interpolated between its
    # smoothed neighbours rather than extrapolated by a one-sided polynomial
    out[w <= 0] = np.nan
    return _fill(out)


def _fill(out):
    """Fill NaN samples in time per point and coordinate by monotone cubic (PCHIP)
    interpolation between the supported ones (no overshoot), held at the ends."""
    from scipy.interpolate import PchipInterpolator

    T, P, C = out.shape
    bad = ~np.isfinite(out).all(axis=2)
    if not bad.any():
        return out
    t = np.arange(T, dtype=np.float64)
    for p in np.flatnonzero(bad.any(axis=0)):
        good = ~bad[:, p]
        n = int(good.sum())
        if n == 0:
            continue
        tg = t[good]
        if n == 1:
            out[:, p] = out[good, p][0]
            continue
        miss = ~good
        vals = PchipInterpolator(tg, out[good, p], axis=0, extrapolate=False)(t[miss])
        out[miss, p] = vals
        out[t < tg[0], p] = out[good, p][0]
        out[t > tg[-1], p] = out[good, p][-1]
    return out
