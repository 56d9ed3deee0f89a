"""Generator bodies of the background analyses (run by superqt GeneratorWorkers).

Each yields small messages the GUI thread applies to the model; closing the generator (the
worker's ``quit``) stops the work at the next frame.
"""

from __future__ import annotations

import numpy as np

from app.workers.detector import shared_detector, still_detector
from app.workers.engine import make_mode, method_clip, new_warper, open_clip
from tssw.errors import TsswError
from tssw.modes.base import warp_rows

THUMB_HEIGHT = 44
CHUNK = 5  # frames per "points" message: fewer signals, still a live timeline


def open_for_editing(path: str):
    """Open ``path`` once, off the GUI thread (the reader decodes the whole stream to index
    its frames: seconds for a long clip).

    Yields
    ------
    ("error", message) : not a usable video (nothing else is yielded).
    ("opened", ClipInfo, PreviewComputer, reader) : the clip, the preview worker's
        computer and a second reader for the frame worker (the frame index is cached by
        the engine, so the second reader costs a container open, not a decode).
    """
    from app.workers.engine import PreviewComputer

    try:
        reader, info = open_clip(path)
    except TsswError as exc:
        yield ("error", str(exc))
        return
    if info.frame_count < 1:
        reader.close()
        yield ("error", f"{path} has no frames")
        return
    try:
        frames, _ = open_clip(path)
    except TsswError as exc:
        reader.close()
        yield ("error", str(exc))
        return
    yield ("opened", info, PreviewComputer(reader, info), frames)


def scrub_proxy(path: str, progress, cancel):
    """Make (or find) the all-intra scrub proxy of a long-GOP clip.

    Yields nothing for a clip that seeks fast; else ("making", longest GOP), then
    ("proxy", reader of the proxy, longest GOP) or ("error", message). ``progress(done,
    total)`` is called from this thread; ``cancel`` (an Event) stops it, leaving nothing.
    """
    from tssw.errors import Cancelled
    from tssw.video import open_video
    from tssw.video.proxy import longest_gop, make_proxy, needs_proxy

    try:
        with open_video(path) as reader:
            gop, needed = longest_gop(reader), needs_proxy(reader)
    except TsswError as exc:
        yield ("error", str(exc))
        return
    if not needed:
        return
    yield ("making", gop)
    try:
        out = make_proxy(path, progress=progress, cancel=cancel)
        reader, _ = open_clip(str(out))
    except Cancelled:
        return
    except TsswError as exc:
        yield ("error", f"no scrub proxy: {exc}")
        return
    yield ("proxy", reader, gop)


def probe_clip(path: str):
    """Check that ``path`` is a usable video; yields ("error", message) or ("ok", ClipInfo)."""
    try:
        reader, info = open_clip(path)
    except TsswError as exc:
        yield ("error", str(exc))
        return
    reader.close()
    yield ("ok", info)


def landmark_analysis(path: str, thumb_every: int | None = None, track: int | None = None):
    """Track the face through ``path``; yields messages for the GUI thread.

    Yields
    ------
    ("thumb", t, (h, w, 3) uint8 BGR) : a thumbnail every ``thumb_every`` frames.
    ("points", start, (k, 68, 2) float, (k,) float, faces, (k, 68) float, cuts) :
        landmarks and confidences of the followed face (``track``: a track id; None: the
        tracker's choice), ``faces``, a list of k dicts {track id: (68, 2) points} of every
        face in those frames, the per-point confidences (low on a covered part) and the
        frames among them that start a new shot (a list).
    ("progress", done, total)
    """
    import cv2

    from app.workers import analysis_cache
    from tssw.landmarks import FaceTracker

    reader, info = open_clip(path)
    n = info.frame_count
    every = thumb_every or max(1, n // 60)
    key = analysis_cache.clip_key(path) if n > 1 else None  # a still is quick to detect
    entry = analysis_cache.entry_path(key, n, every, track) if key else None
    cached = analysis_cache.load(entry, key, n) if entry is not None else None
    if cached is not None:  # the clip was analysed before: its messages again, at once
        reader.close()
        yield from analysis_cache.replay(cached, n)
        return
    sent_thumbs, sent_points = [], []  # kept for the cache when the analysis ends
    scale = THUMB_HEIGHT / info.height
    # A still photo is a one-frame clip: detect with upsampling, as the makeup template is.
    detector = still_detector() if n == 1 else shared_detector()
    tracker = FaceTracker(detector, fps=float(info.fps), track=track)
    thumbs: list = []

    def frames():
        for t, frame in reader.frames():
            if t % every == 0:
                thumbs.append(
                    (t, cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA))
                )
            yield frame

    pts, conf, faces, pconf, cuts, start = [], [], [], [], [], 0

    def chunk():
        message = ("points", start, np.array(pts), np.array(conf), faces,
                   np.array(pconf).reshape(-1, 68), cuts)  # fmt: skip
        sent_points.append(message)
        return message

    try:
        for res in tracker.track(frames(), total=n):
            while thumbs:
                t, img = thumbs.pop(0)
                sent_thumbs.append((t, img))
                yield ("thumb", t, img)
            pts.append(res.points)
            conf.append(res.confidence)
            faces.append({int(k): np.asarray(v, float) for k, v in res.faces.items()})
            # as LandmarkSequence.from_results: the frame's confidence where none per point
            pc = res.point_confidence
            pconf.append(np.full(68, res.confidence) if pc is None else np.asarray(pc, float))
            if res.cut and res.index > 0:
                cuts.append(int(res.index))
            if len(pts) == CHUNK or res.index == n - 1:
                yield chunk()
                yield ("progress", res.index + 1, n)
                start, pts, conf, faces, pconf, cuts = res.index + 1, [], [], [], [], []
        if pts:
            yield chunk()
    finally:
        reader.close()
    if entry is not None:  # not when closed (cancelled): only a whole analysis is kept
        analysis_cache.store(entry, key, n, sent_thumbs, sent_points)


def retrack(path: str, k: int, stop: int, points: np.ndarray, fps: float):
    """Carry a hand correction of frame ``k`` forward through frames ``k+1 .. stop-1``
    (``FaceTracker.follow``); ``stop`` is the next hand-corrected frame or the clip's end.

    Yields
    ------
    ("progress", done, total) : after each re-tracked frame (``total = stop - k - 1``).
    ("retracked", k + 1, (m, 68, 2) float, (m,) float) : once, at the end: the landmarks
        and confidences of frames ``k+1 .. k+m``; ``m < total`` when the fit degraded at
        frame ``k+m+1`` (the frames from there keep their landmarks). Nothing when closed
        (cancelled) before the end.
    """
    from tssw.landmarks import FaceTracker

    total = stop - k - 1
    reader, _ = open_clip(path)
    frames = reader.frames(k, stop)
    tracker = FaceTracker(shared_detector(), fps=float(fps))
    pts, conf = [], []
    try:
        for res in tracker.follow((f for _, f in frames), points, total=total):
            pts.append(res.points)
            conf.append(res.confidence)
            yield ("progress", res.index, total)
        yield ("retracked", k + 1, np.array(pts).reshape(-1, 68, 2), np.array(conf, float))
    finally:
        frames.close()
        reader.close()


def warp_analysis(spec, size: tuple[int, int], fps: float, level: int = 6, pause=None):
    """Run the warper through the whole clip for the per-frame curves.

    Yields ``("warp", t, cg_iterations, residual_rms, jitter)`` per frame with a face:
    ``jitter`` is the RMS over the ROI of the change of the displacement field from the
    previous frame (px), the quantity TSSW is meant to keep small. Only geometric modes
    are analysed (they need no pixels); other modes yield nothing. While ``pause()`` is
    true (the user is scrubbing or moving a slider) it waits, yielding ``("paused",)``
    every 50 ms so it can still be stopped.
    """
    import time

    from tssw.modes.base import GeometricMode

    while pause is not None and pause():  # before the set-up (a pass over the clip)
        time.sleep(0.05)
        yield ("paused",)
    # a beat between the set-up's steps (seconds each on a long clip): a quit, a new clip or
    # a changed parameter stops the worker there instead of after the whole set-up
    clip = method_clip(spec, size, fps)
    yield ("paused",)
    mode = make_mode(spec.mode, dict(spec.mode_params))
    if not isinstance(mode, GeometricMode):
        return
    mode.prepare(clip)
    yield ("paused",)
    h, w = size
    warper = new_warper(spec, size, level)
    has_face = clip.has_face()
    prev = None
    for t in range(clip.n_frames):
        while pause is not None and pause():
            time.sleep(0.05)
            yield ("paused",)
        if not has_face[t]:
            warper.reset()
            prev = None
            continue
        Q = clip.control_points(t)
        P = mode.targets(t, Q)
        rows = warp_rows(len(P))
        try:
            fld = warper.field(Q[rows], P[rows])
        except ValueError:  # every target outside the frame
            warper.reset()
            prev = None
            continue
        # No ROI when no pixel moved (targets equal to the points): the whole zero field.
        x0, y0, x1, y1 = warper.stats.get("roi") or (0, 0, w, h)
        jitter = np.nan
        if prev is not None:
            d = fld[:, y0:y1, x0:x1] - prev[:, y0:y1, x0:x1]
            jitter = float(np.sqrt(np.mean(np.sum(d * d, axis=0))))
        prev = fld
        yield (
            "warp",
            t,
            int(warper.stats.get("cg_iterations", 0)),
            float(warper.stats.get("residual_rms", np.nan)),
            jitter,
        )
