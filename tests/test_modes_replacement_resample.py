"""Replacement samples the source frame once: the warper moves the source *coordinates*,
and the pasted face is one bicubic remap of the source frame at them.

The source is the bundled sample's real frames 20.. (the mouth open: the warp has work to
do) shrunk to 0.8 (so the alignment enlarges it, with sub-pixel offsets, as on the shared
clips), encoded with the real H.264 writer; the target is frames 0.. (mouth closed).
"""

from fractions import Fraction

import cv2
import numpy as np
import pytest

from tests._render_data import sample_frames, write_clip
from tssw import Warper
from tssw.landmarks import DlibDetector
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
from tssw.modes import Clip, blending, pose, warp_rows
from tssw.modes.replacement import ReplacementMode, ReplacementParams
from tssw.video import open_video

N = 3
SHRINK = 0.8
SOURCE = 20


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    every = sample_frames(SOURCE + N)
    frames, later = every[:N], every[SOURCE:]
    det = DlibDetector()
    pts = np.array([det.detect(f)[0].points for f in frames], dtype=np.float64)
    src_pts = np.array([det.detect(f)[0].points for f in later], dtype=np.float64)
    h, w = frames[0].shape[:2]
    size = (int(round(w * SHRINK)), int(round(h * SHRINK)))
    small = [cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in later]
    path = write_clip(tmp_path_factory.mktemp("rep") / "source.mp4", small)
    with open_video(str(path)) as r:
        decoded = [f for _, f in r.frames()]
    video = VideoIdentity(path.name, size[0], size[1], N, Fraction(25))
    # (x + 0.5) * s - 0.5: pixel centres under cv2.resize
    seq = LandmarkSequence(video=video, points=(src_pts + 0.5) * SHRINK - 0.5)
    mode = ReplacementMode(ReplacementParams(source=path, offset=0))
    mode.attach_landmarks(path, seq)
    mode.prepare(Clip(points=pts, forehead=None, size=(h, w)))
    return frames, decoded, mode


def test_the_pasted_face_is_one_bicubic_remap_of_the_source_frame(setup):
    frames, decoded, mode = setup
    warper = Warper(*frames[0].shape[:2])
    r = warp_rows(68)
    for t, frame in enumerate(frames):
        Q = mode.clip.control_points(t)
        P = mode.targets(t, Q)
        coords, S = mode.source_image(t, frame)
        warped, field = warper.warp(coords, S[r], P[r])
        assert np.abs(field).max() > 1.0  # the warp moves the face
        box = blending.box_of(mode.seam_mask(frame.shape[:2], Q))
        x0, y0, x1, y1 = box
        once = mode.resample(t, warped[y0:y1, x0:x1])
        # The reference: the source frame sampled at A^-1(p + f(p)), computed in float64.
        gx, gy = np.meshgrid(
            np.arange(x0, x1, dtype=np.float64), np.arange(y0, y1, dtype=np.float64)
        )
        inv = pose.invert(mode.align[t])
        px, py = gx + field[0, y0:y1, x0:x1], gy + field[1, y0:y1, x0:x1]
        sx = inv[0, 0] * px + inv[0, 1] * py + inv[0, 2]
        sy = inv[1, 0] * px + inv[1, 1] * py + inv[1, 2]
        src = decoded[int(mode.map[t])]
        ref = cv2.remap(src, sx.astype(np.float32), sy.astype(np.float32), cv2.INTER_CUBIC,
                        borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
        assert np.abs(once.astype(int) - ref).mean() < 0.3
        # The old path (aligned bicubically, then the warper's remap) strays further from
        # the one-step sampling where the warp moves the face.
        aligned = cv2.warpAffine(src, mode.align[t], frame.shape[1::-1], flags=cv2.INTER_CUBIC,
                                 borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
        twice = cv2.remap(aligned, px.astype(np.float32), py.astype(np.float32), cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_REPLICATE)  # fmt: skip

        moved = np.hypot(field[0, y0:y1, x0:x1], field[1, y0:y1, x0:x1]) > 0.25
        assert moved.sum() > 100
        err_once = np.abs(once.astype(int) - ref)[moved].mean()
        err_twice = np.abs(twice.astype(int) - ref)[moved].mean()
        assert err_once < 0.6 * err_twice  # 0.19 against 0.46 grey levels here


def test_composite_changes_only_the_face(setup):
    frames, _, mode = setup
    warper = Warper(*frames[0].shape[:2])
    r = warp_rows(68)
    frame = frames[0]
    Q = mode.clip.control_points(0)
    P = mode.targets(0, Q)
    coords, S = mode.source_image(0, frame)
    warped, _ = warper.warp(coords, S[r], P[r])
    out = mode.composite(0, frame, warped, Q, P)
    seam = mode.seam_mask(frame.shape[:2], Q)
    outside = cv2.dilate(seam, np.ones((5, 5), np.uint8)) == 0
    assert np.array_equal(out[outside], frame[outside])
    # Inside: the source face (the same person, so close to the frame but not equal).
    inside = cv2.erode(seam, np.ones((9, 9), np.uint8)) > 0
    d = np.abs(out[inside].astype(int) - frame[inside]).mean()
    assert 0.3 < d < 20
