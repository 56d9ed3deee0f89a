"""Face thumbnails of the makeup template photo and the replacement source clip (a worker's
body), so the mode panel shows which face is loaded.

The face is searched on the photo (or the clip's middle frame) with the shared box-fit
detector, upsampled when the fast scan finds none, and cropped with a margin; without a
face the whole picture is shown, and the caption says no face was found.
"""

from __future__ import annotations

import cv2
import numpy as np

SIZE = 96  # px, the thumbnail's longer side
PHOTO_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def picture(path: str) -> np.ndarray | None:
    """(H, W, 3) uint8 BGR: the photo, or the middle frame of the clip (None: unreadable)."""
    if path.lower().endswith(PHOTO_EXT):
        return cv2.imread(path, cv2.IMREAD_COLOR)
    from tssw.video import open_video

    try:
        with open_video(path) as video:
            return video.frame(max(len(video) // 2, 0))
    except Exception:  # an unreadable file: the panel says so
        return None


def face_crop(image: np.ndarray, detector) -> tuple[np.ndarray, bool]:
    """The largest face of ``image`` with a margin (or the whole image) and whether a face
    was found; scaled so the longer side is :data:`SIZE` px."""
    faces = detector.detect(image) or detector.detect_fine(image)
    found = bool(faces)
    crop = image
    if found:
        x0, y0, x1, y1 = faces[0].bbox
        m = 0.35 * max(x1 - x0, y1 - y0)
        h, w = image.shape[:2]
        ax0, ay0 = int(max(x0 - m, 0)), int(max(y0 - m, 0))
        ax1, ay1 = int(min(x1 + m, w)), int(min(y1 + m, h))
        crop = image[ay0:ay1, ax0:ax1]
    s = SIZE / max(crop.shape[:2])
    crop = cv2.resize(
        crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR
    )
    return np.ascontiguousarray(crop), found


def thumbnail(kind: str, path: str):
    """Generator (a worker's body): yields ``(kind, path, crop or None, face_found)``."""
    from app.workers.face_box import detector

    image = picture(path)
    if image is None:
        yield kind, path, None, False
        return
    crop, found = face_crop(image, detector())
    yield kind, path, crop, found
