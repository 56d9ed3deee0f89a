"""The makeup template photo checked and cleaned before any transfer.

A template is a photo (h, w, 3) uint8 BGR with one or more faces. :func:`prepare_template`

1. picks the face (the largest, unless the caller names one) and says so when there were
   several;
2. estimates the head's yaw and pitch from its 68 landmarks (:func:`head_pose`: a generic
   3D face fitted with ``cv2.solvePnP``); above ``MIRROR_DEG`` of yaw the occluded half is
   replaced by the visible half mirrored (:func:`mirror_visible_half`), above
   ``REFUSE_DEG`` of yaw or pitch the photo is refused with a message;
3. masks what is not skin inside the face (glasses, hair, hands: :func:`skin_mask`, a
   Gaussian colour model in CIELAB fitted on the cheeks and nose) so it is not transferred.

The result is a :class:`Template`: a BGRA image whose alpha is the skin mask (so the warp
carries the mask with the colour), its (68, 2) points and notes for the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from tssw.errors import LandmarkError
from tssw.landmarks.layout import mirror68

MIRROR_DEG = 20.0
REFUSE_DEG = 40.0
YAW_GAIN = 1.1
PROFILE_DEG = 50.0

# A generic face (mm, x right, y down, z away from the camera): nose tip, chin, the outer
# eye corners and the mouth corners (iBUG 30, 8, 36, 45, 48, 54).
_MODEL = np.array(
    [[0.0, 0.0, 0.0], [0.0, 330.0, 65.0], [-225.0, -170.0, 135.0], [225.0, -170.0, 135.0],
     [-150.0, 150.0, 125.0], [150.0, 150.0, 125.0]]
)  # fmt: skip
_MODEL_ROWS = [30, 8, 36, 45, 48, 54]


@dataclass
class Template:
    """A checked template.

    Attributes
    ----------
    image : (h, w, 4) uint8 BGRA; alpha 255 on skin, 0 on what must not be transferred.
    points : (68, 2) float64 landmarks of the face used.
    yaw, pitch : estimated head angles in degrees (yaw > 0: turned to the image's right).
    notes : human-readable sentences on what was done (several faces, mirroring, masking).
    masked : fraction of the face hull masked as non-skin.
    """

    image: np.ndarray
    points: np.ndarray
    yaw: float
    pitch: float
    notes: list[str] = field(default_factory=list)
    masked: float = 0.0


def head_pose(points68: np.ndarray, size_hw) -> tuple[float, float]:
    """(yaw, pitch) in degrees of a face from its (68, 2) landmarks in an image (h, w).

    Yaw is positive when the face looks towards the image's right; pitch positive when it
    looks down. Yaw comes from the face's left-right asymmetry: ``r = (d_right - d_left) /
    (d_right + d_left)`` with ``d`` the nose tip's distances to the three jaw points below
    each ear (0 for a frontal face, towards +-1 in profile), ``yaw = -YAW_GAIN *
    asin(r)``; ``YAW_GAIN`` 1.1 matches a generic 3D face fitted by ``cv2.solvePnP`` on
    clearly turned photos (LFPW, 300-W: 26 to 39 degrees) while a generic-model PnP reads
    frontal GRID speakers as 26 to 30 degrees, so it only gives the pitch. A nose tip
    outside the outline on its side reads as a profile (``PROFILE_DEG``). Good to about 5
    to 10 degrees: enough to tell a frontal from a turned photo.
    """
    p = np.asarray(points68, dtype=np.float64)
    left = np.linalg.norm(p[30] - p[[1, 2, 3]], axis=1).sum()
    right = np.linalg.norm(p[30] - p[[15, 14, 13]], axis=1).sum()
    r = (right - left) / max(right + left, 1e-9)
    yaw = -YAW_GAIN * np.degrees(np.arcsin(np.clip(r, -1.0, 1.0)))
    # Past about 45 degrees the nose tip leaves the face's outline on the side it turns to
    # (the far cheek's points then lie inside it): a profile, whatever the ratio says.
    if p[30, 0] < p[[1, 2, 3], 0].mean():
        yaw = min(yaw, -PROFILE_DEG)
    elif p[30, 0] > p[[13, 14, 15], 0].mean():
        yaw = max(yaw, PROFILE_DEG)
    h, w = size_hw
    img = p[_MODEL_ROWS]
    # The optical axis through the face, a normal lens: where the face sits in the photo
    # (or a wide canvas around it) does not read as a turn.
    f = 2.0 * float(max(h, w))
    c = img.mean(axis=0)
    K = np.array([[f, 0, c[0]], [0, f, c[1]], [0, 0, 1.0]])
    ok, rvec, _ = cv2.solvePnP(_MODEL, img, K, None, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise LandmarkError("cannot estimate the template face's pose from its landmarks")
    R, _ = cv2.Rodrigues(rvec)
    # The face's forward direction (towards the camera, -z in the model) in camera axes.
    fwd = R @ np.array([0.0, 0.0, -1.0])
    pitch = np.degrees(np.arctan2(fwd[1], -fwd[2]))
    return float(yaw), float(pitch)


def face_size(points68: np.ndarray) -> float:
    """Area of the landmarks' bounding box in pixels^2 (to pick the largest face)."""
    p = np.asarray(points68, dtype=np.float64)
    return float(np.ptp(p[:, 0]) * np.ptp(p[:, 1]))


def _hull(shape_hw, pts) -> np.ndarray:
    mask = np.zeros(shape_hw, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(pts).astype(np.int32)), 255)
    return mask


def face_hull_mask(shape_hw, points68: np.ndarray) -> np.ndarray:
    """uint8 (h, w) mask of the face: the jaw and the brows lifted by a fifth of the face."""
    from tssw.modes.blending import face_outline

    return _hull(shape_hw, face_outline(points68))


def skin_mask(image: np.ndarray, points68: np.ndarray, threshold: float = 3.5):
    """Mask of the skin inside the face hull, from its colour statistics.

    A Gaussian in CIELAB chroma (a, b) is fitted on sure-skin patches (both cheeks and the
    nose, away from eyes and mouth); a hull pixel is skin when its Mahalanobis distance is
    below ``threshold`` and its lightness within the skin's spread plus a shading margin.
    The eyes and the mouth are kept (they are not skin-coloured, but they are the face:
    the transfer treats them by their own masks) unless the skin around them is mostly
    masked too (sunglasses, a hand over the mouth).

    Returns
    -------
    mask : (h, w) uint8, 255 on skin (and the eyes and mouth) inside the hull.
    masked : fraction of the hull that is not skin.
    """
    from tssw.modes import pose

    p = np.asarray(points68, dtype=np.float64)
    h, w = image.shape[:2]
    hull = face_hull_mask((h, w), p)
    patches = np.zeros((h, w), np.uint8)
    for tri in ((1, 31, 40), (15, 35, 47), (28, 31, 35), (2, 48, 31), (14, 54, 35)):
        patches |= _hull((h, w), p[list(tri)])
    width = np.ptp(p[pose.JAW, 0])
    r = max(int(0.04 * width), 1)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)
    parts = [cv2.dilate(_hull((h, w), p[part]), k)
             for part in (pose.RIGHT_EYE, pose.LEFT_EYE, pose.OUTER_LIPS)]  # fmt: skip
    features = np.zeros((h, w), np.uint8)
    for m in parts:
        features |= m
    lab = cv2.cvtColor(image.astype(np.float32) / 255.0, cv2.COLOR_BGR2Lab)
    sample = lab[(patches > 0) & (features == 0)]
    if len(sample) < 30:
        return hull, 0.0
    mu = np.median(sample, axis=0)
    dev = sample - mu
    # A robust covariance: drop the farthest 20% (a strand of hair across a cheek).
    d0 = np.sqrt((dev**2 / (dev.var(axis=0) + 1e-6)).sum(axis=1))
    keep = dev[d0 <= np.quantile(d0, 0.8)]
    # Chroma (a, b) decides; lightness only rules out what is far darker or brighter than
    # any shading of the skin (hair, dark frames, lens glare), since a turned or side-lit
    # face has 20-30 L units of shading.
    cov = np.cov(keep[:, 1:].T) + np.eye(2)
    inv = np.linalg.inv(cov)
    inside = hull > 0
    x = lab[inside] - mu
    d = np.sqrt(np.einsum("ij,jk,ik->i", x[:, 1:], inv, x[:, 1:]))
    sd_l = 1.4826 * float(np.median(np.abs(dev[:, 0])))  # robust (MAD) spread of L
    lo, hi = -(3.0 * sd_l + 15.0), 3.0 * sd_l + 15.0
    ok = (d < threshold) & (x[:, 0] > lo) & (x[:, 0] < hi)
    skin = np.zeros((h, w), np.uint8)
    skin[inside] = np.where(ok, 255, 0).astype(np.uint8)
    skin = cv2.morphologyEx(skin, cv2.MORPH_OPEN, k)
    skin = cv2.morphologyEx(skin, cv2.MORPH_CLOSE, k)
    # An eye or the mouth counts as the face's own (not skin-coloured, but transferred by
    # its own masks) unless the skin around it is mostly gone too: sunglasses, a hand.
    kept = np.zeros((h, w), np.uint8)
    for m in parts:
        around = cv2.subtract(cv2.dilate(m, k, iterations=2), m) > 0
        if around.any() and (skin[around] > 0).mean() >= 0.5:
            kept |= m
    skin = cv2.bitwise_and(cv2.bitwise_or(skin, kept), hull)
    masked = 1.0 - float(np.count_nonzero(skin)) / max(np.count_nonzero(hull), 1)
    # Keep off the edges of what was masked: a hair or a frame's edge is blurred into the
    # skin beside it.
    skin = cv2.erode(skin, k)
    return skin, masked


def visible_side(points68: np.ndarray) -> int:
    """+1 when the image-right half of the face is the more visible one, else -1."""
    p = np.asarray(points68, dtype=np.float64)
    left = np.linalg.norm(p[30] - p[2]) + np.linalg.norm(p[30] - p[3])
    right = np.linalg.norm(p[30] - p[14]) + np.linalg.norm(p[30] - p[13])
    return 1 if right >= left else -1


def mirror_visible_half(image: np.ndarray, points68: np.ndarray) -> np.ndarray:
    """The template with its hidden half replaced by the visible half, mirrored.

    The flipped photo is warped (B-spline warp of its mirrored landmarks onto the
    original's) so the visible side's skin lands on the hidden side's landmarks; the two
    are joined along the face's midline (nose bridge to chin) with a soft seam. Channels
    are kept (BGR or BGRA).
    """
    from tssw import Warper
    from tssw.modes import pose

    p = np.asarray(points68, dtype=np.float64)
    h, w = image.shape[:2]
    flipped = cv2.flip(image, 1)
    fp = mirror68(p, w)
    rows = pose.TO66
    warped, _ = Warper(h, w).warp_image(flipped, fp[rows], p[rows])
    # Signed distance to the midline (a line fitted through bridge, nose, lips and chin).
    mid = p[[27, 28, 29, 30, 33, 51, 57, 8]]
    c = mid.mean(axis=0)
    _, _, vt = np.linalg.svd(mid - c)
    normal = np.array([-vt[0, 1], vt[0, 0]])
    if normal[0] < 0:
        normal = -normal  # points to the image's right
    ys, xs = np.mgrid[0:h, 0:w]
    dist = (xs - c[0]) * normal[0] + (ys - c[1]) * normal[1]
    seam = max(0.04 * np.ptp(p[pose.JAW, 0]), 2.0)
    keep = 1.0 / (1.0 + np.exp(-visible_side(p) * dist / seam))  # 1 on the visible side
    # Only the face changes: the mirrored copy means nothing (or is black) beyond it.
    hull = face_hull_mask((h, w), p)
    r = max(int(0.08 * np.ptp(p[pose.JAW, 0])), 1)
    hull = cv2.dilate(hull, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    region = cv2.GaussianBlur(hull.astype(np.float32) / 255.0, (2 * r + 1,) * 2, r / 2)
    keep = (1.0 - (1.0 - keep) * region)[..., None]
    out = keep * image.astype(np.float32) + (1 - keep) * warped.astype(np.float32)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def prepare_template(image: np.ndarray, faces: list, face_index: int | None = None, name=""):
    """Check a template photo and its detected faces; return a :class:`Template`.

    Parameters
    ----------
    image : (h, w, 3) uint8 BGR.
    faces : the detector's faces (objects with ``.points`` (68, 2)) in any order.
    face_index : which face to use, in order of decreasing size (0 the largest); None for
        the largest.
    name : the photo's name for messages.

    Raises
    ------
    LandmarkError : no face; the face turned more than ``REFUSE_DEG``; a bad face_index.
    """
    label = f"the template photo {name}".strip() if name else "the template photo"
    if not faces:
        raise LandmarkError(f"no face found in {label}")
    order = sorted(range(len(faces)), key=lambda i: -face_size(faces[i].points))
    notes = []
    if face_index is None:
        chosen = order[0]
        if len(faces) > 1:
            notes.append(f"{label} has {len(faces)} faces: using the largest (pick another "
                         "with template_face)")  # fmt: skip
    else:
        if not 0 <= int(face_index) < len(faces):
            raise LandmarkError(f"{label} has {len(faces)} face(s); template_face "
                                f"{face_index} does not exist")  # fmt: skip
        chosen = order[int(face_index)]
        notes.append(f"using face {int(face_index)} of {len(faces)} in {label}")
    pts = np.asarray(faces[chosen].points, dtype=np.float64)
    yaw, pitch = head_pose(pts, image.shape[:2])
    if abs(yaw) > REFUSE_DEG or abs(pitch) > REFUSE_DEG:
        what = "turned" if abs(yaw) >= abs(pitch) else "tilted up or down"
        angle = max(abs(yaw), abs(pitch))
        raise LandmarkError(
            f"the face in {label} is {what} about {angle:.0f} degrees; makeup needs a "
            f"template within {REFUSE_DEG:.0f} degrees of frontal (a frontal photo is best)"
        )
    skin, masked = skin_mask(image, pts)
    bgra = np.dstack([image, skin])
    if abs(yaw) > MIRROR_DEG:
        bgra = mirror_visible_half(bgra, pts)
        side = "right" if visible_side(pts) > 0 else "left"
        notes.append(f"template face turned about {abs(yaw):.0f} degrees: its image-{side} "
                     "half is used, mirrored onto the other side")  # fmt: skip
    if masked > 0.02:
        notes.append(f"{masked:.0%} of the template face is not skin (glasses, hair, hands "
                     "or shadow) and is not transferred")  # fmt: skip
    return Template(bgra, pts, yaw, pitch, notes, masked)
