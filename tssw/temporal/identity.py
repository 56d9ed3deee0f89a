"""Who a face is: dlib's 128-D face descriptor, and a track's gallery of descriptors.

The descriptor is the ResNet of ``face-recognition-models``
(``dlib_face_recognition_resnet_model_v1``): two faces of the same person are usually less
than 0.6 apart (Euclidean), different people more. One descriptor costs tens of ms (about
0.1 s on a loaded 2-core machine), so the tracker computes it only when a track starts and
at (re)detections, never per tracked frame.

A :class:`Gallery` keeps a few descriptors of one track seen at different times (the first
one always), so a person is recognised across the poses and lighting the track went through.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from tssw.errors import LandmarkError

#: Descriptors closer than this are the same person (dlib's own threshold).
SAME_PERSON = 0.6
#: A looser bound used where position agrees too (a face back where the track was lost).
SAME_PERSON_NEAR = 0.7


@lru_cache(maxsize=2)
def _model(path: str):
    """The face recognition network, loaded once per process and shared."""
    import dlib

    try:
        return dlib.face_recognition_model_v1(path)
    except RuntimeError as exc:
        raise LandmarkError(f"cannot load the dlib face recognition model {path}: {exc}") from exc


def recognition_model():
    """dlib's ``face_recognition_model_v1`` (shipped by face-recognition-models)."""
    import face_recognition_models

    return _model(face_recognition_models.face_recognition_model_location())


def face_descriptor(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The 128-D identity descriptor of the face whose 68 landmarks are ``points``.

    Parameters
    ----------
    image : (H, W, 3) uint8 BGR or (H, W) uint8 gray frame
    points : (68, 2) float, ``(x, y)`` pixels (iBUG 68) of that face

    Returns
    -------
    (128,) float64, unit-free; compare with :func:`distance`.
    """
    import dlib

    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (68, 2) or not np.isfinite(pts).all():
        raise ValueError(f"points must be a finite (68, 2) array, got shape {pts.shape}")
    image = np.asarray(image)
    h, w = image.shape[:2]
    # Work on the face's neighbourhood only: the colour conversion of a whole 4K frame
    # would cost more than the chip the network sees (150 px, 25% padding).
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = 0.8 * float((hi - lo).max()) + 4
    x0, y0 = int(max(lo[0] - m, 0)), int(max(lo[1] - m, 0))
    x1, y1 = int(min(hi[0] + m, w)), int(min(hi[1] + m, h))
    crop = image[y0:y1, x0:x1]
    if crop.ndim == 2:
        rgb = cv2.cvtColor(crop, cv2.COLOR_GRAY2RGB)
    else:
        rgb = cv2.cvtColor(np.ascontiguousarray(crop[..., :3]), cv2.COLOR_BGR2RGB)
    local = pts - (x0, y0)
    lx0, ly0 = np.floor(local.min(axis=0)).astype(int)
    lx1, ly1 = np.ceil(local.max(axis=0)).astype(int)
    shape = dlib.full_object_detection(
        dlib.rectangle(int(lx0), int(ly0), int(lx1), int(ly1)),
        [dlib.point(int(round(x)), int(round(y))) for x, y in local],
    )
    return np.asarray(recognition_model().compute_face_descriptor(rgb, shape), dtype=np.float64)


def distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance of two descriptors (< :data:`SAME_PERSON`: the same person)."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def face_crop(image: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The neighbourhood of a face :func:`face_descriptor` reads, copied, and the points in
    it: keep these to compute the descriptor later, without the frame."""
    pts = np.asarray(points, dtype=np.float64)
    h, w = np.asarray(image).shape[:2]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = 0.8 * float((hi - lo).max()) + 8
    x0, y0 = int(max(lo[0] - m, 0)), int(max(lo[1] - m, 0))
    x1, y1 = int(min(hi[0] + m, w)), int(min(hi[1] + m, h))
    return np.array(image[y0:y1, x0:x1]), pts - (x0, y0)


class Gallery:
    """A few descriptors of one person: the first, and later ones that add variety.

    The first descriptor can be deferred (:meth:`defer`): the face's crop is kept and the
    descriptor computed only when the gallery is first asked, so a track that is never
    lost and never near another face costs no descriptor at all.

    Parameters
    ----------
    size : int
        At most this many descriptors (the first is kept, the oldest other one goes).
    stats : dict or None
        When given, ``stats["descriptors"]`` counts the descriptors computed here.
    """

    def __init__(self, size: int = 8, stats: dict | None = None):
        self.size = int(size)
        self.items: list[np.ndarray] = []
        self.pending = None
        self.stats = stats

    def __bool__(self) -> bool:
        return bool(self.items) or self.pending is not None

    def defer(self, image: np.ndarray, points: np.ndarray) -> None:
        """Remember the face (a crop of ``image`` around ``points``) for a first descriptor
        computed on demand."""
        if not self.items:
            self.pending = face_crop(image, points)

    def _resolve(self) -> None:
        if self.pending is not None:
            crop, pts = self.pending
            self.pending = None
            self.items.insert(0, face_descriptor(crop, pts))
            if self.stats is not None:
                self.stats["descriptors"] = self.stats.get("descriptors", 0) + 1

    def distance(self, d: np.ndarray) -> float:
        """Distance of ``d`` to the nearest descriptor kept (inf when empty)."""
        self._resolve()
        if not self.items:
            return float("inf")
        return float(np.linalg.norm(np.asarray(self.items) - d, axis=1).min())

    def add(self, d: np.ndarray) -> None:
        """Keep ``d`` when it is surely this person (< 0.5 from the gallery) and not a
        near-duplicate (> 0.15 from every descriptor kept); the first one is always kept."""
        self._resolve()
        if not self.items:
            self.items.append(np.asarray(d, dtype=np.float64))
            return
        near = self.distance(d)
        if 0.15 < near < 0.5:
            if len(self.items) >= self.size:
                del self.items[1]
            self.items.append(np.asarray(d, dtype=np.float64))
