"""The Mode protocol every editing mode follows, and what the modes share.

A mode turns each frame's landmarks ``Q_t`` into targets ``P_t``, chooses the image that is
warped, and composites the warped image into the output frame. The pipeline calls, per clip
and then per frame::

    mode.prepare(clip)                          # once: neutral frame, beauty target, retiming
    P = mode.targets(t, Q)                      # edited points, same rows as Q
    image, S = mode.source_image(t, frame)      # the image to warp and its points (rows of P)
    warped, _ = warper.warp(image, S, P)        # TSSW (S -> P), image has the frame's size
    out = mode.composite(t, frame, warped, Q, P)

Point arrays here are ``(68 + F, 2)`` float64 ``(x, y)`` pixels: the 68 iBUG points, then
the ``F`` forehead points (7, or 0 when the clip has none). The warper gets the paper's 66
(rows :func:`warp_rows`), i.e. the inner mouth corners 60 and 64 are left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tssw.modes import pose


@dataclass
class Clip:
    """What a mode may know about the whole clip before rendering.

    Attributes
    ----------
    points : (T, 68, 2) float64, NaN rows where no face was found.
    forehead : (T, 7, 2) float64 or None.
    size : (height, width) of the frames in pixels.
    fps : frames per second.
    weight : (T,) float64 or None
        Edit strength per frame in [0, 1] (fades around long gaps, see
        :mod:`tssw.temporal.gaps`); None means full strength wherever there is a face.

    The clip is always the whole video (even when only a range is rendered), so frame
    indices ``t`` are the video's and a neutral frame may lie outside the rendered range.
    """

    points: np.ndarray
    forehead: np.ndarray | None
    size: tuple[int, int]
    fps: float = 25.0
    weight: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def has_face(self) -> np.ndarray:
        """(T,) bool: the frames whose 68 points are all finite."""
        return np.isfinite(self.points).all(axis=(1, 2))

    def control_points(self, t: int) -> np.ndarray:
        """Frame ``t``'s points with the forehead rows appended, (68 + F, 2)."""
        if self.forehead is None:
            return self.points[t].astype(np.float64)
        return np.vstack([self.points[t], self.forehead[t]]).astype(np.float64)


class Mode(Protocol):
    """An editing mode (see the module docstring for the call order)."""

    name: str

    def prepare(self, clip: Clip) -> None: ...

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray: ...

    def source_image(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def composite(
        self, t: int, frame: np.ndarray, warped: np.ndarray, Q: np.ndarray, P: np.ndarray
    ) -> np.ndarray: ...


class GeometricMode:
    """Base for modes that only move the face's own pixels (expression, beauty).

    The warped image is the frame itself with its own points, and compositing is the
    identity: the warp alone is the edit.
    """

    name = "geometric"

    def prepare(self, clip: Clip) -> None:
        self.clip = clip

    def source_image(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return frame, self.clip.control_points(t)

    def composite(self, t, frame, warped, Q, P) -> np.ndarray:
        return warped

    def close(self) -> None:
        """Release files the mode opened (a source clip); nothing by default."""


def warp_rows(n_rows: int) -> np.ndarray:
    """Rows of a (68 + F, 2) point array that go to the warper: the paper's 66 + forehead."""
    return np.concatenate([pose.TO66, np.arange(68, n_rows)])


def check_range(name: str, value: float, lo: float, hi: float, *, lo_open=False) -> float:
    """Return ``float(value)`` or raise ValueError naming the parameter and its range."""
    v = float(value)
    ok = (lo < v if lo_open else lo <= v) and v <= hi and np.isfinite(v)
    if not ok:
        left = "(" if lo_open else "["
        raise ValueError(f"{name} must be in {left}{lo}, {hi}], got {value}")
    return v


def find_neutral(points: np.ndarray) -> int:
    """Index of the most neutral frame of a clip: mouth closed, eyes normally open.

    The score is the inner-lip gap plus the distance of the eyelid gap from the clip's median
    (a blink or a wide-eyed frame is not neutral), both in interocular units; frames without
    a face are never chosen.

    Parameters
    ----------
    points : (T, 68, 2) float, NaN rows for missing faces.
    """
    ok = np.isfinite(points).all(axis=(1, 2))
    if not ok.any():
        raise ValueError("no frame of the clip has a face, so there is no neutral frame")
    p = points[ok]
    mouth = pose.mouth_openness(p)
    eyes = pose.eye_openness(p)
    score = mouth + np.abs(eyes - np.median(eyes))
    return int(np.flatnonzero(ok)[np.argmin(score)])


#: The neutral shape found automatically is the mean of the clip's NEUTRAL_SHARE most neutral
#: face frames (at least one, at most NEUTRAL_MAX), each within NEUTRAL_SLACK (interocular
#: units of the neutral score) of the most neutral, and of every frame within NEUTRAL_TIE of
#: it (as neutral, within the fit's noise); at most NEUTRAL_MAX, spread over the clip's time.
NEUTRAL_SHARE, NEUTRAL_MAX, NEUTRAL_SLACK, NEUTRAL_TIE = 0.1, 50, 0.05, 0.005


def neutral_shape(clip: Clip, neutral: int | None) -> tuple[int, np.ndarray]:
    """The neutral frame and the neutral shape (68, 2) in that frame's pixels.

    A frame the user chose gives its own points. Otherwise the shape is the mean of the
    clip's most neutral frames (:data:`NEUTRAL_SHARE`) and of all frames tied with the most
    neutral one (:data:`NEUTRAL_TIE`), spread over the clip, each taken to the most neutral
    one by the similarity of its stable points. The beauty target is an absolute shape, so
    the neutral shape's error becomes the edit's: one detected frame carries its detector
    noise into every frame (on a photo animated with known motion 1.3-1.8 px of a 4.5 px
    edit), and on a still face the most neutral frames of a smoothed track are neighbours
    sharing one pose's fit bias, which frames from across the clip average out (the edit's
    error on a moving head 0.50 -> 0.39 px RMS). On talking clips the tie admits only
    closed-mouth frames (e.g. 32 of 4,800), so the neutral mouth stays as closed as before.
    """
    if neutral is not None:
        n = check_neutral(clip, neutral)
        return n, clip.points[n].astype(np.float64)
    pts = clip.points
    ok = np.flatnonzero(np.isfinite(pts).all(axis=(1, 2)))
    if not len(ok):
        raise ValueError("no frame of the clip has a face, so there is no neutral frame")
    p = pts[ok].astype(np.float64)
    eyes = pose.eye_openness(p)
    score = pose.mouth_openness(p) + np.abs(eyes - np.median(eyes))
    order = np.argsort(score, kind="stable")
    best_i = int(order[0])
    k = int(np.clip(round(NEUTRAL_SHARE * len(ok)), 1, NEUTRAL_MAX))
    most = order[:k][score[order[:k]] <= score[best_i] + NEUTRAL_SLACK]
    near = np.union1d(most, np.flatnonzero(score <= score[best_i] + NEUTRAL_TIE))  # time order
    if len(near) > NEUTRAL_MAX:
        near = near[np.unique(np.linspace(0, len(near) - 1, NEUTRAL_MAX).round().astype(int))]
    best = p[best_i]
    aligned = [pose.apply(pose.fit_similarity(p[i][pose.STABLE68], best[pose.STABLE68]), p[i])
               for i in near]  # fmt: skip
    return int(ok[best_i]), np.mean(aligned, axis=0)


def check_neutral(clip: Clip, neutral: int | None) -> int:
    """Validate a user-chosen neutral frame (a video frame index) or find one."""
    if neutral is None:
        return find_neutral(clip.points)
    n = int(neutral)
    if not 0 <= n < clip.n_frames:
        raise ValueError(f"neutral frame must be in [0, {clip.n_frames - 1}], got {neutral}")
    if not np.isfinite(clip.points[n]).all():
        raise ValueError(f"neutral frame {neutral} has no face")
    return n
