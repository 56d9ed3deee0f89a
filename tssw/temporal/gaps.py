"""Where a clip's face track is continuous, bridged, faded or lost.

From which frames have a face and where the shots cut, :func:`plan_track` decides:

- **runs**: maximal stretches the smoother treats as one track. A run never crosses a shot
  cut; it does cross a detector dropout of at most ``max_gap`` seconds (a blink of the
  detector, a hand passing), whose frames are **bridged** (points interpolated).
- **weight**: the strength of the edit per frame in [0, 1]. Around a longer gap (the face
  left, or was covered for long) the edit fades out before and back in after it over
  ``fade`` seconds, so it never switches on or off within one frame. At a cut and at the
  clip's ends the edit starts at full strength (the picture changes there anyway).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackPlan:
    """The plan for one clip.

    Attributes
    ----------
    runs : list of (start, stop)
        Frame ranges ``start <= t < stop`` smoothed as one track (bridged gaps included).
    bridged : (T,) bool
        Frames without a detected face whose points are interpolated.
    weight : (T,) float
        Edit strength per frame (0 where there is no face at all).
    cuts : list of int
        Shot starts used (0 excluded).
    """

    runs: list = field(default_factory=list)
    bridged: np.ndarray | None = None
    weight: np.ndarray | None = None
    cuts: list = field(default_factory=list)

    def report(self, has_face: np.ndarray) -> dict:
        """Counts for the CLI and the render stats."""
        w = self.weight
        return {
            "frames": int(len(w)),
            "detected": int(np.sum(has_face)),
            "bridged": int(np.sum(self.bridged)),
            "faded": int(np.sum((w > 0) & (w < 1))),
            "lost": int(np.sum(w == 0)),
            "runs": len(self.runs),
            "cuts": len(self.cuts),
        }


def plan_track(
    has_face: np.ndarray, fps: float, cuts=(), max_gap: float = 0.3, fade: float = 0.25
) -> TrackPlan:
    """Plan runs, bridges and fades.

    Parameters
    ----------
    has_face : (T,) bool
        Frames where the face was found.
    fps : float
        Frame rate (gap and fade lengths are in seconds).
    cuts : iterable of int
        Frames where a new shot starts.
    max_gap : float
        Longest dropout bridged, seconds (at least one frame).
    fade : float
        Fade-out/in length around a longer gap, seconds (at least two frames).
    """
    has = np.asarray(has_face, dtype=bool)
    T = len(has)
    fps = float(fps) if fps and fps > 0 else 25.0
    gap_max = max(1, int(round(max_gap * fps)))
    n_fade = max(2, int(round(fade * fps)))
    cut_set = sorted({int(c) for c in cuts if 0 < int(c) < T})
    bridged = np.zeros(T, bool)
    shot_edges = [0, *cut_set, T]
    runs: list[tuple[int, int]] = []
    for s0, s1 in zip(shot_edges[:-1], shot_edges[1:], strict=True):
        idx = np.flatnonzero(has[s0:s1]) + s0
        if len(idx) == 0:
            continue
        start = prev = int(idx[0])
        for i in idx[1:]:
            i = int(i)
            if i - prev - 1 > gap_max:
                runs.append((start, prev + 1))
                start = i
            else:
                bridged[prev + 1 : i] = True
            prev = i
        runs.append((start, prev + 1))
    weight = np.zeros(T)
    ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(1, n_fade + 1) / (n_fade + 1)))  # (0, 1)
    starts_of_shots = set(shot_edges[:-1])
    for a, b in runs:
        w = np.ones(b - a)
        if a not in starts_of_shots:  # the face comes back after a long gap: fade in
            k = min(n_fade, b - a)
            w[:k] = np.minimum(w[:k], ramp[:k])
        if b not in set(shot_edges[1:]):  # the face is lost for long: fade out
            k = min(n_fade, b - a)
            w[b - a - k :] = np.minimum(w[b - a - k :], ramp[:k][::-1])
        weight[a:b] = w
    return TrackPlan(runs=runs, bridged=bridged, weight=weight, cuts=cut_set)
