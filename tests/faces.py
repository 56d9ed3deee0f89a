"""The shipped annotated face (resources/faces) for engine tests and benchmarks."""

import pathlib

import cv2
import numpy as np

FACES = pathlib.Path(__file__).resolve().parents[1] / "resources" / "faces"


def lfpw_face():
    """Return ``(image_bgr (H, W, 3), points (68, 2) 0-based (x, y))``."""
    img = cv2.imread(str(FACES / "lfpw_image_0001.png"))
    lines = (FACES / "lfpw_image_0001.pts").read_text().split("{")[1].split("}")[0]
    pts = np.array([[float(v) for v in ln.split()] for ln in lines.strip().splitlines()]) - 1
    return img, pts
