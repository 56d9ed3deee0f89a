"""Render a clip: frames -> landmarks -> mode -> warper -> composite -> encoder.

Landmarks are tracked once per clip and cached (:mod:`tssw.landmarks.cache`: JSON files in
``$TSSW_CACHE`` or ``~/.cache/tssw/landmarks``, keyed by the whole file's BLAKE3 hash), or
read from a file the user gives. Rendering streams: one thread decodes, the calling thread
solves and composites, the writer's thread encodes, so memory stays flat in the clip's length.
Frames without a face are copied unchanged and the warper restarts from MBA when the face
comes back; a clip with no face at all is copied through with a warning, whatever the mode.
Every output frame keeps its input frame's time (variable frame rates stay variable, so
picture and sound stay together). The output is checked and written as
:mod:`tssw.outputs` says: never over an input, an existing file only with
``overwrite=True``, under a temporary name renamed when complete; a failure or a cancel
leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np

from tssw.errors import Cancelled
from tssw.modes import Clip, make_mode, warp_rows
from tssw.video.transcoder import read_ahead
from tssw.warp import DEFAULT_BETA, METHODS, Warper


def cache_dir() -> Path:
    """Folder of cached landmark files (see :mod:`tssw.landmarks.cache`)."""
    from tssw.landmarks.cache import cache_dir as folder

    return folder()


def clip_landmarks(path, *, landmarks=None, progress=None, cancel=None, use_cache=True):
    """Landmarks of a whole video, from ``landmarks`` (a JSON file), the cache, or tracking.

    Returns
    -------
    tssw.landmarks.sequence.LandmarkSequence (forehead points filled in automatically).

    Raises
    ------
    LandmarkError when the given file belongs to another video; VideoError for bad video.
    """
    from tssw.landmarks import cache, io
    from tssw.landmarks.pipeline import track_video
    from tssw.video import open_video

    path = str(path)
    with open_video(path) as reader:
        info = reader.info
    if landmarks is not None:
        return io.load_json(str(landmarks), info, path)
    key = cache.source_key(path) if use_cache else None
    seq = cache.load(path, info, key) if use_cache else None
    if seq is not None:
        return seq
    # The same tracking as `tssw landmarks` (forehead points and their anchors included).
    seq = track_video(path, progress=progress, cancel=cancel)
    if use_cache:
        cache.store(seq, key)
    return seq


def parse_range(text: str | None, n_frames: int) -> tuple[int, int]:
    """``"A:B"`` (end exclusive; either side may be empty) -> (a, b) checked against n."""
    if text is None:
        return 0, n_frames
    if isinstance(text, tuple):
        a, b = text
    else:
        parts = str(text).split(":")
        if len(parts) != 2:
            raise ValueError(f"range must look like A:B (frames, end exclusive), got {text!r}")
        try:
            a = int(parts[0]) if parts[0] else 0
            b = int(parts[1]) if parts[1] else n_frames
        except ValueError:
            raise ValueError(f"range must be two frame numbers A:B, got {text!r}") from None
    if not 0 <= a < b <= n_frames:
        raise ValueError(f"range {a}:{b} is not inside the clip's {n_frames} frames")
    return int(a), int(b)


def render(
    input_path,
    output_path,
    mode="expression",
    params: dict | None = None,
    *,
    landmarks=None,
    method: str = "tssw",
    alpha: float = 0.8,
    beta: float = DEFAULT_BETA,
    frame_range=None,
    progress=None,
    cancel=None,
    crf: int = 18,
    preset: str = "veryfast",
    landmark_progress=None,
    overwrite: bool = False,
) -> dict:
    """Render an edited copy of a video.

    Parameters
    ----------
    input_path : str or Path: a video file, an image, a folder of images or a pattern.
    output_path : str or Path: an .mp4/.m4v/.mov; its folder is created.
    mode : a mode name (see :data:`tssw.modes.MODE_NAMES`) or a built mode object.
    params : keyword parameters of the mode when ``mode`` is a name.
    landmarks : a landmarks JSON file for the input, or None to track (cached).
    method, alpha, beta : the warper's (see :class:`tssw.Warper`).
    frame_range : "A:B" or (a, b), frames ``a <= t < b``; None for all.
    progress : callable(done, total) for rendered frames; ``landmark_progress`` likewise
        for tracking.
    cancel : object with ``is_set()``; when set the render stops and raises Cancelled.
    overwrite : replace an existing ``output_path`` (otherwise OutputError).

    Returns
    -------
    dict with ``frames``, ``faces`` (frames edited), ``seconds``, ``fps``, per-stage
    median milliseconds (``ms_targets``, ``ms_warp``, ``ms_composite``) and ``warnings``
    (one-line texts, e.g. a clip without a face copied through).
    """
    from tssw.video import VideoWriter, open_video

    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    from tssw.outputs import check_output

    mode = make_mode(mode, **(params or {})) if isinstance(mode, str) else mode
    mp = getattr(mode, "params", None)
    inputs = [str(input_path), *getattr(mode, "source_paths", ())]
    inputs += [getattr(mp, k) for k in ("template", "training_set") if getattr(mp, k, None)]
    with open_video(str(input_path)) as reader:
        info = reader.info
        out = check_output(output_path, "video", inputs=inputs, overwrite=overwrite)
        a, b = parse_range(frame_range, info.frame_count)
        Warper(info.height, info.width, alpha=alpha, beta=beta, method=method)  # validates
        for src in getattr(mode, "source_paths", ()):
            mode.attach_landmarks(src, clip_landmarks(src, progress=landmark_progress,
                                                      cancel=cancel))  # fmt: skip
        seq = clip_landmarks(input_path, landmarks=landmarks, progress=landmark_progress,
                             cancel=cancel)  # fmt: skip
        forehead = seq.forehead if np.isfinite(seq.forehead).any() else None
        clip = Clip(seq.points, forehead, (info.height, info.width), float(info.fps))
        warnings = []
        if not seq.found[a:b].any():  # nothing to edit: copy through, whatever the mode
            warnings.append(f"no face found in frames {a}:{b}; the clip is copied unchanged")
            mode = _CopyThrough()
        mode.prepare(clip)
        ts = reader.timestamps()
        t1 = ts[b - 1] + (ts[b] - ts[b - 1] if b < len(ts) else 1.0 / float(info.fps))
        writer = VideoWriter(
            out, info.width, info.height, info.fps, crf=crf, preset=preset,
            audio_source=str(input_path) if info.has_audio else None,
            audio_range=(float(ts[a]), float(t1)), input_path=str(input_path),
            timestamps=ts[a:b] if info.variable_frame_rate else None, overwrite=True,
        )  # fmt: skip
        t_start = time.perf_counter()
        try:
            stats = _loop(reader, writer, mode, clip, a, b, method, alpha, beta,
                          progress, cancel)  # fmt: skip
        except BaseException:
            writer.abort()
            raise
        finally:
            getattr(mode, "close", lambda: None)()
        writer.close()
    # End to end includes the encoder's tail (flushed at close).
    stats["seconds"] = time.perf_counter() - t_start
    stats["fps"] = stats["frames"] / max(stats["seconds"], 1e-9)
    stats["warnings"] = warnings
    return stats


class _CopyThrough:
    """The mode of a range without a face: nothing to prepare, no frame is edited."""

    warps = False

    def prepare(self, clip) -> None:
        pass


def _loop(reader, writer, mode, clip, a, b, method, alpha, beta, progress, cancel) -> dict:
    H, W = clip.size
    warper = Warper(H, W, alpha=alpha, beta=beta, method=method)
    warps = getattr(mode, "warps", True)
    times = {"targets": [], "warp": [], "composite": []}
    faces, done, fresh = 0, 0, True
    start = time.perf_counter()
    # decoding runs ahead on its own thread; closing the generator stops and joins it
    with contextlib.closing(read_ahead(reader.frames(a, b))) as frames:
        for t, frame in frames:
            if cancel is not None and cancel.is_set():
                raise Cancelled("rendering was cancelled; no output was written")
            out = frame
            if clip.has_face()[t]:
                t0 = time.perf_counter()
                Q = clip.control_points(t)
                P = mode.targets(t, Q)
                image, S = mode.source_image(t, frame)
                t1 = time.perf_counter()
                warped = image
                if warps:
                    if fresh:
                        warper.reset()
                    rows = warp_rows(len(P))
                    try:
                        warped, _ = warper.warp(image, S[rows], P[rows])
                    except ValueError:  # every target outside the frame: leave it be
                        warped = None
                t2 = time.perf_counter()
                if warped is not None:
                    out = mode.composite(t, frame, warped, Q, P)
                    faces += 1
                    fresh = False
                else:
                    fresh = True
                times["targets"].append(t1 - t0)
                times["warp"].append(t2 - t1)
                times["composite"].append(time.perf_counter() - t2)
            else:
                fresh = True  # the face is gone: restart from MBA when it returns
            writer.write(out)
            done += 1
            if progress is not None:
                progress(done, b - a)
    seconds = time.perf_counter() - start
    med = {f"ms_{k}": 1e3 * float(np.median(v)) if v else 0.0 for k, v in times.items()}
    return {"frames": done, "faces": faces, "seconds": seconds,
            "fps": done / max(seconds, 1e-9), **med}  # fmt: skip
