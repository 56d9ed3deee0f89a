"""Keyframed mode parameters: a value per frame from a few keys, and the edit weight it means.

A key is ``(frame, value, ramp)``; between two keys the value follows the left key's ramp,
``"linear"`` or ``"ease"`` (smoothstep, ``3u^2 - 2u^3``: zero slope at both keys); before
the first key and after the last the value holds. :func:`curve` gives the (T,) values.

The geometric modes move each target point by a displacement proportional to their
parameter's distance from neutral (expression: ``c - 1``; beauty: ``strength``), so a
keyframed parameter is rendered exactly as the mode built at the farthest key's value
(:func:`keyed_mode_value`) with its displacement scaled per frame by
:func:`edit_weight` in [0, 1], the weight ``tssw.pipeline.FrameRenderer`` already applies
to fades (``P = Q + w (P - Q)``; a transfer mode cross-dissolves). Keys on both sides of
neutral (an expression exaggerated then neutralized) would need a negative weight: they
are refused.
"""

from __future__ import annotations

import numpy as np

RAMPS = ("linear", "ease")
#: Keyframable parameters per mode and their neutral value (no edit).
NEUTRAL = {("expression", "c"): 1.0, ("beauty", "strength"): 0.0}


def curve(keys, n: int) -> np.ndarray:
    """(n,) float64 values of the keys ``[(frame, value, ramp), ...]`` (any order)."""
    keys = sorted((int(t), float(v), str(r)) for t, v, r in keys)
    if not keys:
        raise ValueError("a keyframed parameter needs at least one key")
    for _, _, r in keys:
        if r not in RAMPS:
            raise ValueError(f"ramp must be one of {', '.join(RAMPS)}; got {r!r}")
    t = np.arange(n, dtype=np.float64)
    out = np.full(n, keys[0][1])
    for (t0, v0, ramp), (t1, v1, _) in zip(keys, keys[1:], strict=False):
        inside = (t >= t0) & (t <= t1)
        u = (t[inside] - t0) / max(t1 - t0, 1)
        if ramp == "ease":
            u = u * u * (3.0 - 2.0 * u)
        out[inside] = v0 + (v1 - v0) * u
    out[t > keys[-1][0]] = keys[-1][1]
    return out


def keyed_mode_value(mode: str, param: str, keys) -> float:
    """The value the mode is built with: the key farthest from neutral."""
    neutral = _neutral(mode, param)
    values = [float(v) for _, v, _ in keys]
    above = [v for v in values if v > neutral]
    below = [v for v in values if v < neutral]
    if above and below:
        raise ValueError(f"{param} keys must all be on one side of {neutral:g} "
                         f"(no edit); got {min(values):g} and {max(values):g}")  # fmt: skip
    return max(values, key=lambda v: abs(v - neutral))


def edit_weight(mode: str, param: str, keys, n: int) -> np.ndarray:
    """(n,) float64 in [0, 1]: each frame's displacement relative to the mode built at
    :func:`keyed_mode_value` (0 where the parameter is neutral: the frame is unedited)."""
    neutral = _neutral(mode, param)
    base = keyed_mode_value(mode, param, keys)
    if base == neutral:
        return np.zeros(n)
    return np.clip((curve(keys, n) - neutral) / (base - neutral), 0.0, 1.0)


def _neutral(mode: str, param: str) -> float:
    try:
        return NEUTRAL[(mode, param)]
    except KeyError:
        names = ", ".join(f"{m}.{p}" for m, p in NEUTRAL)
        raise ValueError(f"{mode}.{param} cannot be keyframed (only {names})") from None
