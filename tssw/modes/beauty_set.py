"""The beauty training set: rated neutral face shapes in a scale-free frame.

The normalized face frame puts the midpoint between the eye centers at the origin, the eye
line along +x and the interocular distance (between the eye centers) at 1. Distances in it
are in interocular units, so the kernel width ``sigma`` of the beauty mode is too.

The bundled set, ``resources/beauty/scut_neutral.npz``, is built from SCUT-FBP5500's dlib
68-point shapes by :func:`build_from_scut` (run ``python -m tssw.modes.beauty_set SRC OUT``);
see ``resources/beauty/README.md`` for provenance and terms (non-commercial research only).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import Delaunay

from tssw.modes import pose

DEFAULT_SET = Path(__file__).resolve().parents[2] / "resources" / "beauty" / "scut_neutral.npz"


def normalize(points68: np.ndarray) -> np.ndarray:
    """Normalize shapes to the eye frame; (68, 2) or (N, 68, 2) in, same shape out."""
    p = np.asarray(points68, dtype=np.float64)
    single = p.ndim == 2
    p = p[None] if single else p
    r = p[:, pose.RIGHT_EYE].mean(axis=1)
    left = p[:, pose.LEFT_EYE].mean(axis=1)
    mid, d = (r + left) / 2, left - r
    iod = np.linalg.norm(d, axis=1)
    c, s = d[:, 0] / iod, d[:, 1] / iod
    x, y = p[..., 0] - mid[:, None, 0], p[..., 1] - mid[:, None, 1]
    # Rotate by -angle of the eye line and divide by the interocular distance.
    out = np.stack([(c[:, None] * x + s[:, None] * y), (-s[:, None] * x + c[:, None] * y)], -1)
    out /= iod[:, None, None]
    return out[0] if single else out


def delaunay_edges(mean_shape68: np.ndarray) -> np.ndarray:
    """Undirected edges (E, 2) of the Delaunay triangulation of the paper's 66 points.

    Indices refer to the 68-point layout (the two inner mouth corners are never used).
    """
    pts = np.asarray(mean_shape68)[pose.TO66]
    tri = Delaunay(pts).simplices
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    return pose.TO66[e]


def distance_vectors(shapes68: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Edge lengths (N, E) (or (E,) for one shape) of shapes over ``edges`` (E, 2)."""
    p = np.asarray(shapes68, dtype=np.float64)
    return np.linalg.norm(p[..., edges[:, 0], :] - p[..., edges[:, 1], :], axis=-1)


@dataclass(frozen=True)
class TrainingSet:
    """Rated neutral shapes in the normalized eye frame.

    Attributes
    ----------
    shapes : (N, 68, 2) float64, normalized (interocular distance 1).
    scores : (N,) float64 attractiveness ratings (SCUT: mean of 60 raters, 1 to 5).
    sex : (N,) str, "F", "M" or "" when unknown.
    train : (N,) bool, the split a predictor may be fitted on (all True for a user's set).
    """

    shapes: np.ndarray
    scores: np.ndarray
    sex: np.ndarray
    train: np.ndarray

    def subset(self, mask: np.ndarray) -> TrainingSet:
        """The faces where ``mask`` (N,) is true."""
        return TrainingSet(self.shapes[mask], self.scores[mask], self.sex[mask], self.train[mask])

    def for_sex(self, sex: str) -> TrainingSet:
        """Female ("F"), male ("M") or all ("any") faces."""
        if sex == "any":
            return self
        if sex not in ("F", "M"):
            raise ValueError(f"sex must be 'F', 'M' or 'any', got {sex!r}")
        sub = self.subset(self.sex == sex)
        if len(sub.scores) < 5:
            raise ValueError(f"the training set has only {len(sub.scores)} faces with sex {sex}")
        return sub


def load(path: str | Path | None = None) -> TrainingSet:
    """Load the bundled set, or a user's shapes ``.npz`` (``shapes`` (N, 68, 2), ``scores``).

    A user's file may also hold ``sex`` ("F"/"M") or SCUT-style ``group`` (AF, AM, CF, CM)
    and ``train`` (bool, the predictor's split); shapes may be in any pixel frame.
    """
    path = Path(path) if path is not None else DEFAULT_SET
    if not path.is_file():
        raise FileNotFoundError(f"beauty training set not found: {path}")
    try:
        d = np.load(path, allow_pickle=False)
        shapes = np.asarray(d["shapes"], dtype=np.float64)
        scores = np.asarray(d["scores"], dtype=np.float64)
    except (KeyError, ValueError, OSError) as exc:
        raise ValueError(f"{path} is not a shapes file with 'shapes' and 'scores': {exc}") from None
    if shapes.ndim != 3 or shapes.shape[1:] != (68, 2) or len(scores) != len(shapes):
        raise ValueError(
            f"{path}: expected shapes (N, 68, 2) and scores (N,), got "
            f"{shapes.shape} and {scores.shape}"
        )
    ok = np.isfinite(shapes).all(axis=(1, 2)) & np.isfinite(scores)
    if "sex" in d.files:
        sex = np.asarray(d["sex"]).astype(str)
    elif "group" in d.files:
        sex = np.array([g[-1] if g[-1:] in ("F", "M") else "" for g in d["group"].astype(str)])
    else:
        sex = np.full(len(scores), "")
    train = np.asarray(d["train"], bool) if "train" in d.files else np.ones(len(scores), bool)
    # Always (re)normalize: it is idempotent, and it removes the float16 rounding of the
    # bundled file, so every loaded shape has exactly interocular distance 1.
    shapes = normalize(shapes)
    ts = TrainingSet(shapes, scores, sex, train).subset(ok)
    if len(ts.scores) < 5:
        raise ValueError(f"{path}: a training set needs at least 5 valid faces")
    return ts


def build_from_scut(src: str | Path, out: str | Path) -> dict:
    """Build the bundled neutral set from ``scut_fbp5500_dlib68.npz``.

    Kept: mouth_open < 0.05, |yaw_proxy| < 0.08, |roll| < 10 degrees, not ``suspect``; of each
    duplicate pair (``dup_photo_pairs``, ``dup_landmark_pairs``) the second is dropped.
    Shapes are stored normalized as float16 (0.001 interocular units, ~0.1 px on a face).
    """
    d = np.load(src, allow_pickle=False)
    keep = (
        (d["mouth_open"] < 0.05)
        & (np.abs(d["yaw_proxy"]) < 0.08)
        & (np.abs(d["roll_deg"]) < 10)
        & ~d["suspect"]
    )
    names = d["names"].astype(str)
    dups = {b for _, b in np.concatenate([d["dup_photo_pairs"], d["dup_landmark_pairs"]])}
    keep &= ~np.isin(names, list(dups))
    group = d["group"].astype(str)
    np.savez_compressed(
        out,
        shapes=normalize(d["shapes"][keep]).astype(np.float16),
        scores=d["scores"][keep].astype(np.float32),
        sex=np.array([g[-1] for g in group[keep]]),
        group=group[keep],
        names=names[keep],
        train=d["split60"][keep] == 1,
        normalized=np.array(True),
    )
    return {"kept": int(keep.sum()), "of": len(names)}


if __name__ == "__main__":  # pragma: no cover - maintenance entry point
    print(build_from_scut(sys.argv[1], sys.argv[2]))
