"""Compositing shared by makeup and replacement: face masks, CIELAB layers, Poisson blending.

Layers (after Guo and Sim 2009): in CIELAB, the lightness ``L`` is split by an
edge-preserving filter (OpenCV's guided filter, guided by ``L`` itself) into a *structure*
layer (large-scale shading) and a *detail* layer (``L - structure``: pores, freckles,
texture); ``a`` and ``b`` are the *colour* layer. All layer images here are float32 with
``L`` in [0, 100] and ``a``, ``b`` centred on 0 (OpenCV's float Lab).

Poisson blending (Perez et al. 2003) keeps the pasted region's gradients and takes its
boundary from the frame. Its result is the pasted image plus a membrane, the harmonic
interpolation of the boundary mismatch; the membrane is smooth, so it is computed with
``cv2.seamlessClone`` on a downscaled copy and upsampled, which is what keeps makeup and
replacement fast at 720p.
"""

from __future__ import annotations

import cv2
import numpy as np

from tssw.modes import pose


def _hull_mask(shape_hw, points, value=255) -> np.ndarray:
    mask = np.zeros(shape_hw, np.uint8)
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) >= 3:
        hull = cv2.convexHull(np.round(pts).astype(np.int32))
        cv2.fillConvexPoly(mask, hull, value, lineType=cv2.LINE_AA)
    return mask


def face_outline(points68: np.ndarray, forehead: np.ndarray | None = None) -> np.ndarray:
    """Points (K, 2) whose convex hull is the face: the jaw plus the forehead.

    Without forehead points the brows, lifted by a fifth of the eye-to-chin height, stand in
    for the hairline.
    """
    p = np.asarray(points68, dtype=np.float64)
    if forehead is not None and np.isfinite(forehead).all():
        return np.vstack([p[pose.JAW], forehead])
    eyes = p[pose.EYES].mean(axis=0)
    up = eyes - p[8]
    return np.vstack([p[pose.JAW], p[pose.BROWS] + 0.2 * up])


def face_mask(shape_hw, points68, forehead=None, shrink: float = 0.0) -> np.ndarray:
    """uint8 mask (H, W), 255 inside the face outline, shrunk by ``shrink`` x face width."""
    mask = _hull_mask(shape_hw, face_outline(points68, forehead))
    if shrink > 0:
        width = np.ptp(np.asarray(points68)[pose.JAW, 0])
        r = max(int(round(shrink * width)), 1)
        box = box_of(mask, pad=r + 1)
        if box is not None:  # erode only the face's box (a full 720p frame cost 7 ms)
            x0, y0, x1, y1 = box
            k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)
            mask[y0:y1, x0:x1] = cv2.erode(mask[y0:y1, x0:x1], k)
    return mask


def feature_mask(shape_hw, points68, grow: float = 0.08) -> np.ndarray:
    """uint8 mask of the eyes (with brows) and the mouth, grown by ``grow`` x face width.

    These keep the frame's own detail in makeup transfer (a template's eyes and teeth are
    not skin).
    """
    p = np.asarray(points68, dtype=np.float64)
    width = np.ptp(p[pose.JAW, 0])
    mask = np.zeros(shape_hw, np.uint8)
    for part in (pose.RIGHT_EYE, pose.LEFT_EYE, pose.INNER_LIPS):
        mask |= _hull_mask(shape_hw, p[part])
    r = max(int(round(grow * width)), 1)
    # A square kernel: OpenCV dilates with it in time independent of its size (an ellipse
    # of this radius cost 4 ms a frame at 720p); the masks are feathered afterwards.
    return cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * r + 1,) * 2))


def lips_mask(shape_hw, points68) -> np.ndarray:
    """uint8 mask of the lips: the outer lip polygon minus the inner one."""
    p = np.asarray(points68, dtype=np.float64)
    mask = np.zeros(shape_hw, np.uint8)
    outer = np.round(p[pose.OUTER_LIPS]).astype(np.int32)
    inner = np.round(p[pose.INNER_LIPS]).astype(np.int32)
    cv2.fillPoly(mask, [outer], 255, lineType=cv2.LINE_AA)
    cv2.fillPoly(mask, [inner], 0, lineType=cv2.LINE_AA)
    return mask


def feather(mask: np.ndarray, radius: float) -> np.ndarray:
    """Soft float32 mask in [0, 1] from a uint8 mask, blurred over ``radius`` pixels."""
    m = mask.astype(np.float32) / 255.0
    if radius >= 0.5:
        k = int(2 * round(radius) + 1)
        m = cv2.GaussianBlur(m, (k, k), radius / 2)
    return m


def to_lab(bgr: np.ndarray) -> np.ndarray:
    """uint8 BGR -> float32 CIELAB (L in [0, 100])."""
    return cv2.cvtColor(bgr.astype(np.float32) / 255.0, cv2.COLOR_BGR2Lab)


def from_lab(lab: np.ndarray) -> np.ndarray:
    """float32 CIELAB -> uint8 BGR (clipped)."""
    bgr = cv2.cvtColor(lab, cv2.COLOR_Lab2BGR)
    return np.clip(bgr * 255.0 + 0.5, 0, 255).astype(np.uint8)


def decompose(lab: np.ndarray, radius: int, eps: float = 100.0, fast: bool = False):
    """Split float Lab (H, W, 3) into (structure L, detail L, colour ab (H, W, 2)).

    ``radius`` of the guided filter is in pixels (scale it with the face); ``eps`` is in
    L units squared: edges with a contrast well above sqrt(eps) stay in the structure.
    ``fast``: the fast guided filter (He and Sun 2015): the filter's linear coefficients
    are computed at half size and upsampled, then applied to the full-size L (the
    structure keeps full-size edges; 3-4x cheaper for face-sized radii).
    """
    L = np.ascontiguousarray(lab[..., 0])
    r = int(max(radius, 1))
    if not fast or r < 4:
        structure = cv2.ximgproc.guidedFilter(L, L, r, float(eps))
        return structure, L - structure, lab[..., 1:]
    h, w = L.shape
    small = cv2.resize(L, (max(w // 2, 1), max(h // 2, 1)), interpolation=cv2.INTER_AREA)
    k = (r // 2) * 2 + 1
    mean = cv2.blur(small, (k, k))
    var = cv2.blur(small * small, (k, k)) - mean * mean
    a = var / (var + eps)
    b = mean - a * mean
    a = cv2.resize(cv2.blur(a, (k, k)), (w, h), interpolation=cv2.INTER_LINEAR)
    b = cv2.resize(cv2.blur(b, (k, k)), (w, h), interpolation=cv2.INTER_LINEAR)
    structure = a * L + b
    return structure, L - structure, lab[..., 1:]


def lab_membrane(src_lab: np.ndarray, dst_lab: np.ndarray, mask: np.ndarray, work_size=96):
    """Poisson membrane of float Lab images (H, W, 3) over ``mask`` (uint8), full size.

    ``src_lab + membrane`` is the Poisson blend of ``src`` into ``dst`` inside the mask (its
    boundary values from ``dst``, its gradients from ``src``). The membrane is harmonic and
    smooth, so it is solved (``cv2.seamlessClone``) at about ``work_size`` pixels and
    upsampled: no full-size colour conversion is needed, which is what makes makeup's colour
    layer cheap at 720p. Zero outside the mask's box.
    """
    h, w = mask.shape
    f = min(1.0, work_size / max(h, w))
    size = (max(int(w * f), 8), max(int(h * f), 8))
    s_s = cv2.resize(src_lab, size, interpolation=cv2.INTER_AREA)
    d_s = cv2.resize(dst_lab, size, interpolation=cv2.INTER_AREA)
    m_s = cv2.resize(mask, size, interpolation=cv2.INTER_NEAREST)
    m_s[[0, -1], :] = 0
    m_s[:, [0, -1]] = 0
    if not m_s.any():
        return np.zeros_like(src_lab)
    s8, d8 = from_lab(s_s), from_lab(d_s)
    bx, by, bw, bh = cv2.boundingRect(m_s)
    cloned = cv2.seamlessClone(s8, d8, m_s, (bx + bw // 2, by + bh // 2), cv2.NORMAL_CLONE)
    membrane = to_lab(cloned) - to_lab(s8)
    return cv2.resize(membrane, (w, h), interpolation=cv2.INTER_LINEAR)


def poisson_blend(src: np.ndarray, dst: np.ndarray, mask: np.ndarray, work_size=160,
                  feather_px: float = 1.5):  # fmt: skip
    """Poisson-blend ``src`` into ``dst`` (same size uint8 BGR) inside ``mask`` (uint8).

    The membrane (boundary mismatch interpolated harmonically) is solved by
    ``cv2.seamlessClone`` at about ``work_size`` pixels across the mask's box and
    upsampled; the blended face is laid over ``dst`` with an edge feathered inwards over
    ``feather_px`` pixels; outside the mask the result is ``dst``.
    """
    box = box_of(mask, pad=4)
    if box is None:
        return dst.copy()
    x0, y0, x1, y1 = box
    s, d, m = src[y0:y1, x0:x1], dst[y0:y1, x0:x1], mask[y0:y1, x0:x1]
    h, w = m.shape
    f = min(1.0, work_size / max(h, w))
    size = (max(int(w * f), 8), max(int(h * f), 8))
    s_s = cv2.resize(s, size, interpolation=cv2.INTER_AREA)
    d_s = cv2.resize(d, size, interpolation=cv2.INTER_AREA)
    m_s = cv2.resize(m, size, interpolation=cv2.INTER_NEAREST)
    # seamlessClone needs the mask off the border of the destination.
    m_s[[0, -1], :] = 0
    m_s[:, [0, -1]] = 0
    if not m_s.any():
        return dst.copy()
    # seamlessClone centres the mask's bounding box on ``centre``: put it where it is.
    bx, by, bw, bh = cv2.boundingRect(m_s)
    centre = (bx + bw // 2, by + bh // 2)
    cloned = cv2.seamlessClone(s_s, d_s, m_s, centre, cv2.NORMAL_CLONE)
    membrane = cloned.astype(np.float32) - s_s.astype(np.float32)
    membrane = cv2.resize(membrane, (w, h), interpolation=cv2.INTER_LINEAR)
    # The soft edge lies inside the mask (eroded by its width), so nothing from outside it.
    r = max(int(round(feather_px)), 1)
    inner = cv2.erode(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    alpha = feather(inner, feather_px)[..., None]
    blended = s.astype(np.float32) + membrane
    out = dst.copy()
    region = alpha * blended + (1 - alpha) * d.astype(np.float32)
    out[y0:y1, x0:x1] = np.clip(region + 0.5, 0, 255).astype(np.uint8)
    return out


def box_of(mask: np.ndarray, pad: int = 0):
    """(x0, y0, x1, y1) bounding box of a mask's non-zero pixels grown by ``pad``, or None."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return None
    H, W = mask.shape
    return (max(x - pad, 0), max(y - pad, 0), min(x + w + pad, W), min(y + h + pad, H))
