"""Face detection and 68-point fitting with dlib (HOG frontal detector + shape predictor).

The shape predictor is the 68-point model ``face-recognition-models`` ships, so nothing is
downloaded at run time. Both dlib parts see an 8-bit grayscale image (the predictor's
features are pixel intensities, so colour adds nothing and costs a conversion).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from tssw.errors import LandmarkError
from tssw.landmarks.confidence import shape_plausibility

#: The HOG detector scans an 80x80 window: faces smaller than this (in the image it
#: sees, after downscaling and upsampling) are not found.
HOG_WINDOW = 80
#: Smallest face (box width, pixels of the input frame) :meth:`DlibDetector.detect_fine`
#: searches for.
MIN_FACE = 60


@dataclass
class Face:
    """One detected face.

    Attributes
    ----------
    bbox : tuple of 4 floats
        ``(x0, y0, x1, y1)`` pixels in the input image (x1, y1 exclusive).
    points : (68, 2) float array
        iBUG-68 landmarks, ``(x, y)`` pixels, 0-based.
    score : float
        The HOG detector's score (higher is surer; about 0 at its threshold).
    """

    bbox: tuple[float, float, float, float]
    points: np.ndarray
    score: float

    @property
    def area(self) -> float:
        return max(self.bbox[2] - self.bbox[0], 0.0) * max(self.bbox[3] - self.bbox[1], 0.0)


def box_iou(a, b) -> float:
    """Intersection over union of two ``(x0, y0, x1, y1)`` boxes."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def to_gray(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR or (H, W) uint8 -> contiguous (H, W) uint8 gray."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"images must be uint8, got {image.dtype}")
    if image.ndim == 2:
        return np.ascontiguousarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    raise ValueError(f"images must be (H, W, 3) BGR or (H, W) gray, got shape {image.shape}")


#: Box shifts (fractions of the box's size) the fits of one face start from; the first is
#: the box itself (see ``DlibDetector(fit_samples=...)``).
FIT_SHIFTS = ((0.0, 0.0), (0.03, 0.0), (-0.03, 0.0), (0.0, 0.03), (0.0, -0.03))


class DlibDetector:
    """dlib's HOG frontal face detector with the 68-point shape predictor.

    Parameters
    ----------
    upsample : int
        Times dlib doubles the (downscaled) image before scanning; each doubling finds
        faces half as large and costs about 4x the time.
    downscale_to : int or None
        Detection runs on a copy whose longest side is at most this many pixels (the
        landmarks are then fitted on the full-resolution image). The smallest face found is
        about ``80 * longest_side / downscale_to / 2**upsample`` pixels wide.
    threshold : float
        HOG score a window needs to count as a face (dlib's default is 0).
    fit_size : int or None
        dlib's predictor returns whole-pixel points; faces whose box is smaller than this
        many pixels are fitted in an enlarged copy of their region, so the points have a
        1/scale px step. On the webcam clips 400 cut still-face jitter by about a quarter
        (0.39 to 0.29 px/frame) for 0.5 ms per fit, NME unchanged. None fits at the
        image's own resolution.
    fit_samples : int
        The predictor's answer depends on the box it starts from (its cascade begins at the
        mean shape placed in the box), so each face is fitted from this many boxes (the
        given one, then shifted by 3% of its size: :data:`FIT_SHIFTS`) and the fits are
        averaged. On a photo animated with known motion 5 halved the frame-to-frame
        jitter of the points (1.23 to 0.58 px) and cut their error against the fit on the
        original photo by a fifth (1.87 to 1.49 px), for four more predictor runs per fit.
    """

    def __init__(
        self,
        upsample: int = 0,
        downscale_to: int | None = 640,
        threshold: float = 0.0,
        fit_size: int | None = 400,
        fit_samples: int = 5,
    ):
        import dlib
        import face_recognition_models

        if upsample < 0 or (downscale_to is not None and downscale_to < HOG_WINDOW):
            raise ValueError("upsample must be >= 0 and downscale_to >= 80 (or None)")
        self.upsample = int(upsample)
        self.downscale_to = downscale_to
        self.threshold = float(threshold)
        self.fit_size = fit_size
        self.fit_samples = int(fit_samples)
        self._dlib = dlib
        self._detector = dlib.get_frontal_face_detector()
        self._predictor = _shape_predictor(face_recognition_models.pose_predictor_model_location())

    def _scan(self, gray: np.ndarray, upsample: int, threshold: float):
        """Run the HOG detector; returns [(x0, y0, x1, y1, score)] in ``gray``'s pixels."""
        rects, scores, _ = self._detector.run(gray, upsample, threshold)
        return [
            (r.left(), r.top(), r.right() + 1, r.bottom() + 1, float(s))
            for r, s in zip(rects, scores, strict=True)
        ]

    def detect(self, image: np.ndarray) -> list[Face]:
        """Find frontal faces and fit their 68 points (the fast scale only).

        Parameters
        ----------
        image : (H, W, 3) uint8 BGR or (H, W) uint8 gray

        Returns
        -------
        list of Face, largest box first (empty when there is no face).
        """
        gray = to_gray(image)
        h, w = gray.shape
        scale = 1.0
        if self.downscale_to is not None and max(h, w) > self.downscale_to:
            scale = self.downscale_to / max(h, w)
        return self._detect_at(gray, scale, self.upsample)

    def _detect_at(self, gray: np.ndarray, scale: float, upsample: int = 0) -> list[Face]:
        """Scan ``gray`` resized by ``scale`` and fit the faces found at full resolution."""
        small = gray
        if scale != 1.0:
            interp = cv2.INTER_AREA if scale < 1.0 else cv2.INTER_LINEAR
            small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=interp)
        faces = []
        for x0, y0, x1, y1, score in self._scan(small, upsample, self.threshold):
            box = (x0 / scale, y0 / scale, x1 / scale, y1 / scale)
            pts = self._fit_gray(gray, box)
            faces.append(Face(bbox=box, points=pts, score=score))
        faces.sort(key=lambda f: -f.area)
        return faces

    def fine_scales(self, shape: tuple[int, int], min_face: float = MIN_FACE) -> list[float]:
        """The scales :meth:`detect_fine` scans after the fast one, coarse to fine.

        A scan at scale ``s`` finds faces of at least ``80 / s`` pixels (the HOG window), so
        the last scale is ``80 / min_face`` (above 1: the frame is upsampled); the steps in
        between double, so a face found at a coarse step costs no fine scan.
        """
        h, w = shape[:2]
        s = 1.0
        if self.downscale_to is not None and max(h, w) > self.downscale_to:
            s = self.downscale_to / max(h, w)
        s *= 2.0**self.upsample  # the fast scan's effective scale
        last = HOG_WINDOW / float(min_face)
        out = []
        while s * 1.01 < last:
            s = min(2.0 * s, last)
            if last / s < 1.5:
                s = last
            out.append(s)
        return out

    def detect_fine(self, image: np.ndarray, min_face: float = MIN_FACE, accept=None):
        """Search finer scales, coarse to fine, for faces the fast scale misses.

        Parameters
        ----------
        image : (H, W, 3) uint8 BGR or (H, W) uint8 gray
        min_face : float
            Smallest face width, in the image's pixels, to find (the last scan upsamples the
            image so such a face fills the 80 px HOG window).
        accept : callable(list of Face) -> bool, or None
            Stop at the first scale whose faces it accepts (None: any face).

        Returns
        -------
        list of Face of the last scale scanned, largest first (empty when none was found).
        """
        gray = to_gray(image)
        faces: list[Face] = []
        for s in self.fine_scales(gray.shape, min_face):
            faces = self._detect_at(gray, s)
            if faces and (accept is None or accept(faces)):
                break
        return faces

    def _fit_gray(self, gray: np.ndarray, bbox) -> np.ndarray:
        size = max(bbox[2] - bbox[0], bbox[3] - bbox[1])
        scale = self.fit_size / size if self.fit_size else 1.0
        if scale <= 1.0:
            return self._predict_boxes(gray, bbox)
        # dlib returns whole-pixel points: fit in an enlarged copy of the face region so the
        # rounding step is 1/scale px (less jitter), at the cost of one small resize.
        h, w = gray.shape
        m = 0.6 * size
        ax0, ay0 = int(max(bbox[0] - m, 0)), int(max(bbox[1] - m, 0))
        ax1, ay1 = int(min(bbox[2] + m, w)), int(min(bbox[3] + m, h))
        if ax1 - ax0 < 4 or ay1 - ay0 < 4:
            return self._predict_boxes(gray, bbox)
        crop = cv2.resize(
            gray[ay0:ay1, ax0:ax1], None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR
        )
        # Pixel centres: x_crop = (x - ax0 + 0.5) * scale - 0.5.
        box = [
            (bbox[0] - ax0 + 0.5) * scale - 0.5,
            (bbox[1] - ay0 + 0.5) * scale - 0.5,
            (bbox[2] - ax0 + 0.5) * scale - 0.5,
            (bbox[3] - ay0 + 0.5) * scale - 0.5,
        ]
        pts = self._predict_boxes(crop, box)
        return (pts + 0.5) / scale - 0.5 + np.array([ax0, ay0])

    def _predict_boxes(self, gray: np.ndarray, bbox) -> np.ndarray:
        """Mean of the predictor's fits from the box and its shifted copies (FIT_SHIFTS)."""
        x0, y0, x1, y1 = bbox
        size = max(x1 - x0, y1 - y0)
        fits = [self._predict(gray, (x0 + dx * size, y0 + dy * size, x1 + dx * size,
                                     y1 + dy * size))
                for dx, dy in FIT_SHIFTS[: max(1, self.fit_samples)]]  # fmt: skip
        return fits[0] if len(fits) == 1 else np.mean(fits, axis=0)

    def _predict(self, gray: np.ndarray, bbox) -> np.ndarray:
        x0, y0, x1, y1 = (int(round(v)) for v in bbox)
        rect = self._dlib.rectangle(x0, y0, max(x1 - 1, x0 + 1), max(y1 - 1, y0 + 1))
        shape = self._predictor(gray, rect)
        return np.array([(p.x, p.y) for p in shape.parts()], dtype=np.float64)

    def fit(self, image: np.ndarray, bbox) -> tuple[np.ndarray, float]:
        """Run the shape predictor in a given box (tracking uses a box from earlier points).

        Parameters
        ----------
        image : (H, W, 3) uint8 BGR or (H, W) uint8 gray
        bbox : (x0, y0, x1, y1) pixels, the box the detector would have given

        Returns
        -------
        points : (68, 2) float array of (x, y)
        confidence : float in [0, 1]
            Shape plausibility only (:func:`tssw.landmarks.confidence.shape_plausibility`);
            the tracker adds an appearance check.
        """
        if not np.all(np.isfinite(bbox)) or bbox[2] <= bbox[0] or bbox[3] <= bbox[1]:
            raise ValueError(f"bbox must be finite (x0, y0, x1, y1) with x1 > x0, y1 > y0: {bbox}")
        pts = self._fit_gray(to_gray(image), bbox)
        return pts, shape_plausibility(pts)

    def face_score(self, image: np.ndarray, bbox, floor: float = -1.0, min_iou=0.45) -> float:
        """Best HOG score of a window on ``bbox``: evidence that a face really is there.

        The region around the box (1.5 times its size) is rescaled so the box is about 1.15 HOG
        windows wide and scanned with a lowered threshold, so this costs a few milliseconds
        whatever the resolution. Only windows overlapping the box by ``min_iou`` (intersection
        over union) count, so a face next to a drifted fit does not vouch for it. Returns
        ``floor`` when no such window scores above it.
        """
        gray = to_gray(image)
        x0, y0, x1, y1 = bbox
        size = max(x1 - x0, y1 - y0)
        if not np.isfinite(size) or size < 8:
            return floor
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        h, w = gray.shape
        half = 0.75 * size  # the box plus a quarter of its size around: faces move less per frame
        ax0, ay0 = int(max(cx - half, 0)), int(max(cy - half, 0))
        ax1, ay1 = int(min(cx + half, w)), int(min(cy + half, h))
        if ax1 - ax0 < 16 or ay1 - ay0 < 16:
            return floor
        crop = gray[ay0:ay1, ax0:ax1]
        f = 1.15 * HOG_WINDOW / size
        crop = cv2.resize(crop, None, fx=f, fy=f, interpolation=cv2.INTER_AREA if f < 1 else 1)
        pad = 0
        if min(crop.shape) < HOG_WINDOW:
            pad = HOG_WINDOW - min(crop.shape) + 8
            crop = cv2.copyMakeBorder(crop, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
        found = self._scan(np.ascontiguousarray(crop), 0, floor)
        best = floor
        for wx0, wy0, wx1, wy1, score in found:
            # Back to image pixels; only a window on the box counts, not a face beside it.
            win = [ax0 + (wx0 - pad) / f, ay0 + (wy0 - pad) / f]
            win += [ax0 + (wx1 - pad) / f, ay0 + (wy1 - pad) / f]
            if box_iou(win, bbox) >= min_iou:
                best = max(best, score)
        return best


@lru_cache(maxsize=2)
def _shape_predictor(path: str):
    """The 68-point model, loaded once per process and shared by every detector.

    Loading the 100 MB model holds the GIL for about half a second (measured in the editor),
    whatever thread does it; its ``__call__`` only reads the model, so instances share it.
    """
    import dlib

    try:
        return dlib.shape_predictor(path)
    except RuntimeError as exc:  # a damaged install: say which file
        raise LandmarkError(f"cannot load the dlib shape predictor {path}: {exc}") from exc
