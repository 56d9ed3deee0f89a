"""Synthetic scenes built from the shipped real face for engine benchmarks.

The face of ``resources/faces`` (a real photo with human 68-point annotations) is scaled and
placed in a frame of the requested size, so speed and coherence are measured on a real
face's geometry and texture without the development data.
"""

from __future__ import annotations

import pathlib

import cv2
import numpy as np

from tssw.landmarks.io import read_pts

FACES = pathlib.Path(__file__).resolve().parents[2] / "resources" / "faces"
MOUTH_CHIN = np.r_[5:12, 48:68]  # lower jaw and both lips (iBUG 68, 0-based)


def load_face():
    """Return ``(image_bgr, points (68, 2))`` of the shipped annotated face (0-based)."""
    img = cv2.imread(str(FACES / "lfpw_image_0001.png"))
    if img is None:
        raise FileNotFoundError(f"missing {FACES / 'lfpw_image_0001.png'}")
    return img, read_pts(str(FACES / "lfpw_image_0001.pts"))


def face_frame(height, width, face_fraction=0.45):
    """A ``height x width`` frame with the face centred, its height ``face_fraction`` of H.

    Returns
    -------
    frame : ndarray, (H, W, 3) uint8
    points : ndarray, (68, 2)
    """
    img, pts = load_face()
    face_h = np.ptp(pts[:, 1])
    scale = face_fraction * height / face_h
    centre = pts.mean(0)
    m = np.array([[scale, 0, width / 2 - scale * centre[0]],
                  [0, scale, height / 2 - scale * centre[1]]])  # fmt: skip
    frame = cv2.warpAffine(img, m, (width, height), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REFLECT)  # fmt: skip
    return frame, pts @ m[:, :2].T + m[:, 2]


def mouth_edit(points, amount):
    """Expression-like edit: lips and chin move away from the mouth centre by ``amount``.

    ``amount`` is in units of the inter-ocular distance (outer eye corners 36, 45).
    """
    iod = np.linalg.norm(points[45] - points[36])
    out = points.copy()
    centre = points[48:68].mean(0)
    d = points[MOUTH_CHIN] - centre
    out[MOUTH_CHIN] = points[MOUTH_CHIN] + amount * iod * d / (
        np.linalg.norm(d, axis=1, keepdims=True).max()
    )
    return out
