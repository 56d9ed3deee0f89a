"""Named shape controls (a Face-Aware Liquify for video): eye size, jaw, smile, ...

Each control is a displacement of the landmarks defined in *face coordinates*: the frame of
the mean shape (:func:`tssw.landmarks.layout.mean_shape68`: centred on the face, eyes level,
y down, 1 unit = the outer-eye-corner distance). Every frame's similarity from the mean
shape's stable points to its own (:func:`tssw.landmarks.similarity.fit_similarity`,
smoothed over the clip) takes the frame's points into face coordinates; there the controls
move them, and the move is mapped back, so an edit scales and turns with the head and keeps
the frame's own expression (a blink stays a blink with bigger eyes).

Every control takes a value in ``[-1, 1]`` (0: no change); the values add up. At +1:

===============  ==================================================================
eyes             each eye 25 % larger about its own centre (-1: 25 % smaller)
eye_distance     each eye 0.05 units outwards (the distance between them +0.1)
face_width       the jaw outline 8 % wider about the nose axis (temples half of it)
jaw              the jaw angles 12 % wider (-1: a narrower, V-shaped lower face)
chin             the chin 0.10 units lower (a longer chin)
forehead         the forehead points 0.15 units higher (needs the clip's forehead rows)
nose_width       the nose wings 25 % wider
nose_length      the nose tip and base 0.06 units lower
mouth_width      the mouth 15 % wider about its centre
smile            the mouth corners 0.05 units up and 0.02 out (-1: down, a frown)
lips             the outer lip line 0.03 units further from the mouth line (fuller lips)
===============  ==================================================================

Points are ``(68 + F, 2)`` float64 ``(x, y)`` pixels like every mode's (F = 7 forehead
rows or 0). The edited targets go through :mod:`tssw.modes.guard`, so extreme settings are
limited before they could fold the warp.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from tssw.landmarks.layout import STABLE, mean_shape68
from tssw.landmarks.similarity import apply_similarity, fit_similarity, invert, smooth_transforms
from tssw.modes import guard
from tssw.modes.base import Clip, GeometricMode, check_range

_MEAN = mean_shape68()
_STABLE = np.array(STABLE)

#: The controls in display order: (name, label, what +1 does).
CONTROLS = (
    ("eyes", "Eye size", "eyes 25% larger"),
    ("eye_distance", "Eye distance", "eyes 0.05 face units further apart each"),
    ("face_width", "Face width", "face outline 8% wider"),
    ("jaw", "Jaw", "jaw angles 12% wider (negative: V-line)"),
    ("chin", "Chin height", "chin 0.1 face units lower"),
    ("forehead", "Forehead height", "forehead 0.15 face units higher"),
    ("nose_width", "Nose width", "nose wings 25% wider"),
    ("nose_length", "Nose length", "nose tip 0.06 face units lower"),
    ("mouth_width", "Mouth width", "mouth 15% wider"),
    ("smile", "Smile", "mouth corners up (negative: down)"),
    ("lips", "Lip thickness", "lips fuller (negative: thinner)"),
)
CONTROL_NAMES = tuple(c[0] for c in CONTROLS)
RANGE = (-1.0, 1.0)


def _weights(n: int, pairs: dict[int, float]) -> np.ndarray:
    w = np.zeros(n)
    for i, v in pairs.items():
        w[i] = v
    return w


_JAW_W = _weights(68, {2: 0.3, 3: 0.6, 4: 1.0, 5: 1.0, 6: 0.7, 7: 0.3,
                       9: 0.3, 10: 0.7, 11: 1.0, 12: 1.0, 13: 0.6, 14: 0.3})  # fmt: skip
_CHIN_W = _weights(68, {4: 0.1, 5: 0.25, 6: 0.55, 7: 0.85, 8: 1.0, 9: 0.85, 10: 0.55,
                        11: 0.25, 12: 0.1})  # fmt: skip
_NOSE_W = _weights(68, {31: 1.0, 32: 0.6, 34: 0.6, 35: 1.0})
_NOSE_L = _weights(68, {28: 0.15, 29: 0.4, 30: 0.7, 31: 1.0, 32: 1.0, 33: 1.0, 34: 1.0, 35: 1.0})
_SMILE = _weights(68, {48: 1.0, 54: 1.0, 60: 1.0, 64: 1.0, 49: 0.45, 59: 0.45, 53: 0.45,
                       55: 0.45, 61: 0.35, 67: 0.35, 63: 0.35, 65: 0.35})  # fmt: skip
_LIPS_UP = _weights(68, {49: 0.6, 50: 0.9, 51: 1.0, 52: 0.9, 53: 0.6})
_LIPS_DOWN = _weights(68, {55: 0.6, 56: 0.9, 57: 1.0, 58: 0.9, 59: 0.6})


@dataclass(frozen=True)
class ShapeParams:
    """Values of the named controls, each in ``[-1, 1]`` (see the module docstring)."""

    eyes: float = 0.0
    eye_distance: float = 0.0
    face_width: float = 0.0
    jaw: float = 0.0
    chin: float = 0.0
    forehead: float = 0.0
    nose_width: float = 0.0
    nose_length: float = 0.0
    mouth_width: float = 0.0
    smile: float = 0.0
    lips: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            check_range(f.name, getattr(self, f.name), *RANGE)

    @classmethod
    def from_dict(cls, values: dict | None) -> ShapeParams:
        """Build from a dict of control values (unknown names raise ValueError)."""
        values = dict(values or {})
        unknown = set(values) - set(CONTROL_NAMES)
        if unknown:
            raise ValueError(
                f"unknown shape control {sorted(unknown)[0]!r}; "
                f"the controls are {', '.join(CONTROL_NAMES)}"
            )
        return cls(**{k: float(v) for k, v in values.items()})

    def is_identity(self) -> bool:
        return all(getattr(self, n) == 0.0 for n in CONTROL_NAMES)


def face_offsets(F: np.ndarray, p: ShapeParams) -> np.ndarray:
    """Displacements (K, 2) in face coordinates of the points ``F`` (68 + f, 2), also face
    coordinates, for the control values ``p``; forehead rows from 68 on."""
    F = np.asarray(F, dtype=np.float64)
    D = np.zeros_like(F)
    x = F[:68, 0]
    if p.eyes:
        for eye in (np.arange(36, 42), np.arange(42, 48)):
            c = F[eye].mean(axis=0)
            D[eye] += 0.25 * p.eyes * (F[eye] - c)
    if p.eye_distance:
        D[36:42, 0] -= 0.05 * p.eye_distance
        D[42:48, 0] += 0.05 * p.eye_distance
    if p.face_width:
        D[0:17, 0] += 0.08 * p.face_width * x[0:17]
        if len(F) > 68:
            D[68:, 0] += 0.04 * p.face_width * F[68:, 0]
    if p.jaw:
        D[:68, 0] += 0.12 * p.jaw * _JAW_W * x
    if p.chin:
        D[:68, 1] += 0.10 * p.chin * _CHIN_W
    if p.forehead and len(F) > 68:
        u = F[68:, 0] / max(np.ptp(F[68:, 0]) / 2, 1e-6)
        D[68:, 1] -= 0.15 * p.forehead * (1.0 - 0.3 * np.clip(u, -1, 1) ** 2)
    if p.nose_width:
        D[:68, 0] += 0.25 * p.nose_width * _NOSE_W * (x - F[33, 0])
    if p.nose_length:
        D[:68, 1] += 0.06 * p.nose_length * _NOSE_L
    if p.mouth_width:
        cx = 0.5 * (F[48, 0] + F[54, 0])
        D[48:68, 0] += 0.15 * p.mouth_width * (F[48:68, 0] - cx)
    if p.smile:
        cx = 0.5 * (F[48, 0] + F[54, 0])
        side = np.sign(x - cx)
        D[:68, 1] -= 0.05 * p.smile * _SMILE
        D[:68, 0] += 0.02 * p.smile * _SMILE * side
    if p.lips:
        D[:68, 1] -= 0.03 * p.lips * _LIPS_UP
        D[:68, 1] += 0.03 * p.lips * _LIPS_DOWN
    return D


class ShapeEdit:
    """The named controls applied to a clip's frames (used by the shape and beauty modes).

    ``prepare(clip)`` fits every frame's face-coordinate similarity (smoothed over time);
    ``apply(t, P)`` returns ``P`` (68 + f, 2) moved by the controls in frame ``t``'s pose.
    """

    def __init__(self, params: ShapeParams):
        self.params = params

    def prepare(self, clip: Clip) -> None:
        ok = clip.has_face()
        mats = np.tile(np.eye(2, 3), (clip.n_frames, 1, 1))
        for t in np.flatnonzero(ok):
            mats[t] = fit_similarity(_MEAN[_STABLE], clip.points[t][_STABLE])
        self.to_frame = smooth_transforms(mats, ok)

    def apply(self, t: int, P: np.ndarray) -> np.ndarray:
        P = np.array(P, dtype=np.float64)
        if self.params.is_identity() or not np.isfinite(P[:68]).all():
            return P
        A = self.to_frame[t]
        F = apply_similarity(invert(A), P)
        return P + face_offsets(F, self.params) @ A[:, :2].T


class ShapeMode(GeometricMode):
    """Move single features of the face by the named controls, limited by the fold guard.

    ``report()`` says which frames the guard limited (see :mod:`tssw.modes.guard`).
    """

    name = "shape"

    def __init__(self, params: ShapeParams | None = None):
        self.params = params or ShapeParams()
        self.edit = ShapeEdit(self.params)
        self.guard = guard.FoldGuard()

    def prepare(self, clip: Clip) -> None:
        super().prepare(clip)
        self.edit.prepare(clip)
        self.guard.reset(clip, self.edit.apply)

    def targets(self, t: int, Q: np.ndarray) -> np.ndarray:
        return self.guard.limit(t, Q, self.edit.apply(t, Q))

    def report(self) -> dict:
        return self.guard.report()
