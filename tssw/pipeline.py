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
import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np

from tssw.errors import Cancelled
from tssw.modes import Clip, make_mode, warp_rows
from tssw.modes.base import GeometricMode
from tssw.video.transcoder import read_ahead
from tssw.warp import DEFAULT_ALPHA, DEFAULT_BETA, Warper

# The render's methods: how the track is prepared and which warper solves each frame.
# `tssw bench temporal` chose the default (README, "Temporal coherence").
METHODS = {
    "smooth": "zero-lag face-aligned smoothing of the whole track, then a per-frame "
    "B-spline warp (MBA): the steadiest (default)",
    "smooth-tssw": "the same smoothing, then TSSW with the previous lattice carried by the "
    "face's motion",
    "tssw-follow": "causal TSSW (no look-ahead) whose previous lattice is carried by the "
    "landmarks' similarity, so head motion is not penalized",
    "tssw": "the paper's causal TSSW on the raw track (lattice in image coordinates)",
    "mba": "per-frame multilevel B-spline approximation on the raw track",
    "mls-rigid": "per-frame rigid moving least squares (Schaefer 2006) on the raw track",
    "mls-similarity": "per-frame similarity moving least squares on the raw track",
    "tps": "per-frame thin-plate spline on the raw track",
}
DEFAULT_METHOD = "smooth"


def method_spec(method: str) -> tuple[bool, str, str | bool]:
    """``(smooth the track, Warper method, Warper motion_compensation)`` of a render method."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    if method == "smooth":
        return True, "mba", False
    if method == "smooth-tssw":
        return True, "tssw", "landmarks"
    if method == "tssw-follow":
        return False, "tssw", "landmarks"
    return False, method, False


def prepare_clip(seq, info_or_size, fps: float, method: str = DEFAULT_METHOD) -> tuple:
    """The :class:`~tssw.modes.Clip` a render method's modes see, and the track report.

    Parameters
    ----------
    seq : LandmarkSequence of the whole video.
    info_or_size : (height, width).
    fps : float
    method : a key of :data:`METHODS`.

    Returns
    -------
    (Clip, report dict): smoothed points for the smoothing methods, the raw track otherwise;
    ``Clip.weight`` holds the fades around long gaps.
    """
    from tssw.temporal import prepare_track

    smooth, _, _ = method_spec(method)
    track = prepare_track(seq, fps, smooth=smooth)
    return Clip(track.points, track.forehead, tuple(info_or_size), float(fps),
                weight=track.weight), track.report  # fmt: skip


def track_line(report: dict) -> str:
    """One line of a track report (:func:`prepare_clip`), as ``tssw render`` prints it."""
    return (f"face track: {report['detected']} frames detected, {report['bridged']} bridged, "
            f"{report['faded']} faded, {report['lost']} without a face")  # fmt: skip


def weighted_clip(clip: Clip, edit_weight: np.ndarray | None) -> Clip:
    """``clip`` with its per-frame weight multiplied by ``edit_weight`` ((T,) or None)."""
    if edit_weight is None:
        return clip
    w = np.asarray(edit_weight, dtype=np.float64)
    if w.shape != (clip.n_frames,):
        raise ValueError(f"edit_weight must have one value per frame ({clip.n_frames}), "
                         f"got shape {w.shape}")  # fmt: skip
    base = np.ones(clip.n_frames) if clip.weight is None else clip.weight
    return dataclasses.replace(clip, weight=base * np.clip(w, 0.0, 1.0))


class FrameRenderer:
    """Render single frames of a prepared clip exactly as the export does.

    Parameters
    ----------
    clip : Clip
        From :func:`prepare_clip`; the mode must have been prepared with it.
    mode : a prepared mode object.
    method, alpha, beta : the render's.

    Notes
    -----
    For the per-frame methods (``smooth``, ``mba``, ``mls-*``, ``tps``) frame ``t`` renders
    the same whatever was rendered before, so a preview equals the export. The TSSW methods
    carry a lattice from frame to frame: a call whose ``t`` does not follow the previous
    call's restarts the shot from MBA (warm up with :meth:`advance` from the shot's start to
    reproduce the export).
    """

    def __init__(self, clip: Clip, mode, method: str = DEFAULT_METHOD,
                 alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA):  # fmt: skip
        _, wmethod, motion = method_spec(method)
        H, W = clip.size
        self.clip, self.mode, self.method = clip, mode, method
        self.warper = Warper(H, W, alpha=alpha, beta=beta, method=wmethod,
                             motion_compensation=motion)  # fmt: skip
        self.stateful = wmethod == "tssw"
        self.warps = getattr(mode, "warps", True)
        self.geometric = isinstance(mode, GeometricMode)
        self._has = clip.has_face()
        self._last = None
        self.last_field = None  # (2, H, W) backward displacement of the last warped frame
        self.times = {"targets": [], "warp": [], "composite": []}

    def weight(self, t: int) -> float:
        """Edit strength of frame ``t`` (0 when there is no face)."""
        if not self._has[t]:
            return 0.0
        w = self.clip.weight
        return 1.0 if w is None else float(w[t])

    def _targets(self, t):
        Q = self.clip.control_points(t)
        P = self.mode.targets(t, Q)
        w = self.weight(t)
        if self.geometric and w < 1.0:
            P = Q + w * (P - Q)  # a fade scales the displacement: no ghost
        return Q, P, w

    def advance(self, t: int) -> None:
        """Step the temporal state through frame ``t`` without rendering it (warm-up)."""
        if not self.stateful:
            return
        if self._last is None or t != self._last + 1 or self.weight(t) <= 0:
            self.warper.reset()
        self._last = t
        if self.weight(t) <= 0 or not self.warps:
            return
        Q, P, _ = self._targets(t)
        rows = warp_rows(len(P))
        try:
            self.warper.step(self.clip.control_points(t)[rows], P[rows])
        except ValueError:
            self.warper.reset()

    def render(self, t: int, frame: np.ndarray) -> tuple[np.ndarray, bool]:
        """Frame ``t`` edited: ``(out, edited)``; a faceless frame is returned unchanged."""
        if self.stateful and (self._last is None or t != self._last + 1):
            self.warper.reset()
        self._last = t
        w = self.weight(t)
        self.last_field = None
        if w <= 0:
            self.warper.reset()  # the face is gone: restart from MBA when it returns
            return frame, False
        t0 = time.perf_counter()
        Q, P, w = self._targets(t)
        image, S = self.mode.source_image(t, frame)
        t1 = time.perf_counter()
        warped = image
        if self.warps:
            rows = warp_rows(len(P))
            try:
                warped, self.last_field = self.warper.warp(image, S[rows], P[rows])
            except ValueError:  # every target outside the frame: leave it be
                warped = None
        t2 = time.perf_counter()
        if warped is None:
            self.warper.reset()
            return frame, False
        out = self.mode.composite(t, frame, warped, Q, P)
        if not self.geometric and w < 1.0:  # a transfer fades by cross-dissolve
            out = cv2.addWeighted(out, w, frame, 1.0 - w, 0.0)
        self.times["targets"].append(t1 - t0)
        self.times["warp"].append(t2 - t1)
        self.times["composite"].append(time.perf_counter() - t2)
        return out, True


def cache_dir() -> Path:
    """Folder of cached landmark files (see :mod:`tssw.landmarks.cache`)."""
    from tssw.landmarks.cache import cache_dir as folder

    return folder()


def clip_landmarks(path, *, landmarks=None, progress=None, cancel=None, use_cache=True):
    """Landmarks of a whole video, from ``landmarks`` (a JSON file or a LandmarkSequence
    in memory), the cache, or tracking.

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
        from tssw.landmarks.sequence import LandmarkSequence

        if isinstance(landmarks, LandmarkSequence):  # e.g. the editor's, with hand edits
            landmarks.validate_for(info, path)
            return landmarks
        return io.load_json(str(landmarks), info, path)
    key = cache.source_key(path) if use_cache else None
    seq = cache.load(path, info, key) if use_cache else None
    if seq is not None:
        return seq
    # The same tracking as `tssw landmarks` (forehead points and their anchors included).
    seq = track_video(path, progress=progress, cancel=cancel)
    if use_cache:
        cache.store(seq, key)
    return io.round_trip(seq, info, path)  # the same points as any later render gets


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
    method: str = DEFAULT_METHOD,
    alpha: float = DEFAULT_ALPHA,
    beta: float = DEFAULT_BETA,
    frame_range=None,
    progress=None,
    cancel=None,
    crf: int = 18,
    preset: str = "veryfast",
    landmark_progress=None,
    overwrite: bool = False,
    output_size: tuple[int, int] | None = None,
    edit_weight: np.ndarray | None = None,
) -> dict:
    """Render an edited copy of a video.

    Parameters
    ----------
    input_path : str or Path: a video file, an image, a folder of images or a pattern.
    output_path : str or Path: an .mp4/.m4v/.mov; its folder is created.
    mode : a mode name (see :data:`tssw.modes.MODE_NAMES`) or a built mode object.
    params : keyword parameters of the mode when ``mode`` is a name.
    landmarks : a landmarks JSON file for the input, a LandmarkSequence of it, or None to
        track (cached).
    method : a key of :data:`METHODS` (default ``smooth``).
    alpha, beta : the TSSW weights (see :class:`tssw.Warper`).
    frame_range : "A:B" or (a, b), frames ``a <= t < b``; None for all.
    progress : callable(done, total) for rendered frames; ``landmark_progress`` likewise
        for tracking.
    cancel : object with ``is_set()``; when set the render stops and raises Cancelled.
    overwrite : replace an existing ``output_path`` (otherwise OutputError).
    output_size : (width, height) of the written frames (rendered at the source's size,
        then scaled with area averaging); None keeps the source's size.
    edit_weight : (T,) per-frame edit strength in [0, 1] over the whole video, multiplied
        into the track's fades (keyframes: :func:`tssw.keyframes.edit_weight`).

    Returns
    -------
    dict with ``frames``, ``faces`` (frames edited), ``seconds``, ``fps``, per-stage
    median milliseconds (``ms_targets``, ``ms_warp``, ``ms_composite``) and ``track`` (frames
    detected, bridged, faded and lost: :mod:`tssw.temporal`) and ``warnings`` (one-line
    texts, e.g. a clip without a face copied through).
    """

    def track(info):
        seq = clip_landmarks(input_path, landmarks=landmarks, progress=landmark_progress,
                             cancel=cancel)  # fmt: skip
        clip, report = prepare_clip(seq, (info.height, info.width), float(info.fps), method)
        return weighted_clip(clip, edit_weight), report, seq.found

    return _render(input_path, output_path, mode, params, track, method=method, alpha=alpha,
                   beta=beta, frame_range=frame_range, progress=progress, cancel=cancel,
                   crf=crf, preset=preset, landmark_progress=landmark_progress,
                   overwrite=overwrite, output_size=output_size, audio=True)  # fmt: skip


def render_prepared(
    input_path,
    output_path,
    mode,
    params: dict | None = None,
    *,
    clip: Clip,
    track: dict,
    found: np.ndarray,
    method: str = DEFAULT_METHOD,
    alpha: float = DEFAULT_ALPHA,
    beta: float = DEFAULT_BETA,
    frame_range=None,
    progress=None,
    cancel=None,
    crf: int = 18,
    preset: str = "veryfast",
    landmark_progress=None,
    overwrite: bool = False,
    output_size: tuple[int, int] | None = None,
    audio: bool = True,
) -> dict:
    """:func:`render` with the track prepared elsewhere (no landmarks loaded, no smoothing).

    A split render (:mod:`tssw.batch_split`) prepares a long clip's track once and renders
    its chunks with it. ``clip`` is what :func:`prepare_clip` (then :func:`weighted_clip`)
    returns for the whole video and ``method``, ``track`` its report, ``found`` (T,) bool
    the landmark sequence's detected frames; ``audio=False`` writes the video alone (a
    chunk: the join carries the source's audio once); the other arguments are
    :func:`render`'s, and so is the output (frame for frame, for the same ``clip``).
    """

    def given(info):
        if clip.n_frames != info.frame_count or tuple(clip.size) != (info.height, info.width):
            raise ValueError(f"the prepared track ({clip.n_frames} frames of {clip.size}) is "
                             f"not of {input_path}")  # fmt: skip
        return clip, track, np.asarray(found, dtype=bool)

    return _render(input_path, output_path, mode, params, given, method=method, alpha=alpha,
                   beta=beta, frame_range=frame_range, progress=progress, cancel=cancel,
                   crf=crf, preset=preset, landmark_progress=landmark_progress,
                   overwrite=overwrite, output_size=output_size, audio=audio)  # fmt: skip


def _render(input_path, output_path, mode, params, prepared, *, method, alpha, beta,
            frame_range, progress, cancel, crf, preset, landmark_progress, overwrite,
            output_size, audio) -> dict:  # fmt: skip
    """The body of :func:`render`; ``prepared(info) -> (clip, track report, found)``."""
    from tssw.video import VideoWriter, open_video

    _, wmethod, _ = method_spec(method)
    from tssw.outputs import check_output

    mode = make_mode(mode, **(params or {})) if isinstance(mode, str) else mode
    mp = getattr(mode, "params", None)
    inputs = [str(input_path), *getattr(mode, "source_paths", ())]
    inputs += [getattr(mp, k) for k in ("template", "training_set") if getattr(mp, k, None)]
    with open_video(str(input_path)) as reader:
        info = reader.info
        out = check_output(output_path, "video", inputs=inputs, overwrite=overwrite)
        a, b = parse_range(frame_range, info.frame_count)
        Warper(info.height, info.width, alpha=alpha, beta=beta, method=wmethod)  # validates
        for src in getattr(mode, "source_paths", ()):
            mode.attach_landmarks(src, clip_landmarks(src, progress=landmark_progress,
                                                      cancel=cancel))  # fmt: skip
        clip, track, found = prepared(info)
        warnings = []
        if not found[a:b].any():  # nothing to edit: copy through, whatever the mode
            warnings.append(f"no face found in frames {a}:{b}; the clip is copied unchanged")
            mode = _CopyThrough()
        mode.prepare(clip)
        # Every output frame keeps its input time: a variable rate stays variable.
        ts = reader.timestamps()
        t1 = ts[b - 1] + (ts[b] - ts[b - 1] if b < len(ts) else 1.0 / float(info.fps))
        ow, oh = output_size or (info.width, info.height)
        writer = VideoWriter(
            out, int(ow), int(oh), info.fps, crf=crf, preset=preset,
            audio_source=str(input_path) if info.has_audio and audio else None,
            audio_range=(float(ts[a]), float(t1)), input_path=str(input_path),
            timestamps=ts[a:b] if info.variable_frame_rate else None, overwrite=True,
        )  # fmt: skip
        t_start = time.perf_counter()
        try:
            renderer = FrameRenderer(clip, mode, method, alpha, beta)
            sink = writer if (ow, oh) == (info.width, info.height) else _Scaled(writer)
            stats = _loop(reader, sink, renderer, a, b, progress, cancel)
        except BaseException:
            writer.abort()
            raise
        finally:
            getattr(mode, "close", lambda: None)()
        writer.close()
    # End to end includes the encoder's tail (flushed at close).
    stats["seconds"] = time.perf_counter() - t_start
    stats["fps"] = stats["frames"] / max(stats["seconds"], 1e-9)
    stats = {**getattr(mode, "report", dict)(), **stats}  # what the mode limited or noted
    stats["track"] = track
    stats["method"] = method
    stats["warnings"] = warnings
    return stats


class _Scaled:
    """A writer's ``write`` that first scales the frame to the writer's size."""

    def __init__(self, writer) -> None:
        self.writer = writer

    def write(self, frame: np.ndarray) -> None:
        size = (self.writer.width, self.writer.height)
        self.writer.write(cv2.resize(frame, size, interpolation=cv2.INTER_AREA))


class _CopyThrough:
    """The mode of a range without a face: nothing to prepare, no frame is edited."""

    warps = False

    def prepare(self, clip) -> None:
        pass


def _loop(reader, writer, renderer, a, b, progress, cancel) -> dict:
    faces, done = 0, 0
    start = time.perf_counter()
    # decoding runs ahead on its own thread; closing the generator stops and joins it
    with contextlib.closing(read_ahead(reader.frames(a, b))) as frames:
        for t, frame in frames:
            if cancel is not None and cancel.is_set():
                raise Cancelled("rendering was cancelled; no output was written")
            out, edited = renderer.render(t, frame)
            faces += int(edited)
            writer.write(out)
            done += 1
            if progress is not None:
                progress(done, b - a)
    seconds = time.perf_counter() - start
    times = renderer.times
    med = {f"ms_{k}": 1e3 * float(np.median(v)) if v else 0.0 for k, v in times.items()}
    return {"frames": done, "faces": faces, "seconds": seconds,
            "fps": done / max(seconds, 1e-9), **med}  # fmt: skip
