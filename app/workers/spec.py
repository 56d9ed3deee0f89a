"""What a preview depends on, and the editor's builders of clips, modes and tracks from it.

:class:`PreviewSpec` is a snapshot of everything a preview, the render cache and the export
depend on (mode and parameters, method, landmarks with hand edits and forehead anchors, keys);
:class:`FrameRequest` asks for one frame of it. The functions open a clip, build a mode from
the panel's parameters, carry the forehead, and give the track a method renders with
(:func:`method_clip`) and its warper, through ``tssw``'s public API only. The preview itself is
computed by :mod:`app.workers.engine`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.project.model import ClipInfo
from tssw.errors import TsswError
from tssw.modes.base import Clip

#: TSSW frames warmed up before a previewed frame (the stateful research methods).
WARMUP = 8


def open_clip(path: str):
    """Open ``path`` with the engine's reader; returns ``(reader, ClipInfo)``.

    Raises TsswError (VideoError) with the reason when it is not a usable video.
    """
    from tssw.video import open_video

    reader = open_video(path, cache_size=24)
    info = reader.info
    return reader, ClipInfo(
        path=str(path),
        width=int(info.width),
        height=int(info.height),
        fps=info.fps,
        frame_count=int(info.frame_count),
        has_audio=bool(getattr(info, "has_audio", False)),
    )


def mode_kwargs(name: str, params: dict) -> dict:
    """The engine's keyword parameters (``tssw.modes.make_mode``) for the project's
    settings of mode ``name``; raises ValueError when the mode lacks an input file."""
    if name == "expression":
        return {"c": float(params["c"])}
    if name == "beauty":
        return {"strength": float(params["strength"]), "sex": params["subset"]}
    if name == "shape":
        return {k: float(v) for k, v in params.items()}
    if name == "makeup":
        template = None if params.get("skin_only") else (params.get("template") or None)
        if template is None and not params.get("skin_only"):
            raise ValueError("makeup needs a template photo: drop one on the window "
                             "(or tick skin-only smoothing)")  # fmt: skip
        return {
            "template": template,
            "detail": float(params["detail"]),
            "colour": float(params["colour"]),
            "smooth": float(params["smooth"]),
        }
    if name == "replacement":
        if not params.get("source"):
            raise ValueError("replacement needs a source clip: drop a video on the window")
        offset = None if params.get("auto_offset", True) else int(params["offset"])
        return {"source": params["source"], "offset": offset}
    raise ValueError(f"unknown mode {name!r}")


def make_mode(name: str, params: dict, progress=None, cancel=None):
    """Build the engine's mode; a replacement mode gets its source clip's landmarks
    (tracked once and cached by ``tssw.pipeline.clip_landmarks``)."""
    from tssw.modes import make_mode as engine_make_mode

    try:
        mode = engine_make_mode(name, **mode_kwargs(name, params))
    except FileNotFoundError as exc:
        raise TsswError(str(exc)) from exc
    for src in getattr(mode, "source_paths", ()):
        from tssw.pipeline import clip_landmarks

        mode.attach_landmarks(src, clip_landmarks(src, progress=progress, cancel=cancel))
    return mode


def clip_forehead(points: np.ndarray, anchors: dict) -> np.ndarray | None:
    """(T, 7, 2) forehead points: auto-placed on the first frame with a face, re-placed
    where the user put complete sets (``anchors``: frame -> (7, 2)), propagated by the
    head's pose in between. None when no frame has a face."""
    from tssw.landmarks.forehead import place_forehead, propagate_forehead

    has_face = np.isfinite(points).all(axis=(1, 2))
    if not has_face.any():
        return None
    first = int(np.argmax(has_face))
    keys = {first: place_forehead(points[first])}
    for t, p in anchors.items():
        if np.isfinite(p).all() and has_face[t]:
            keys[int(t)] = p
    try:
        return propagate_forehead(points, keys)
    except TsswError:
        return None


@dataclass(frozen=True)
class PreviewSpec:
    """Everything a preview depends on, snapshotted on the GUI thread.

    ``points`` (T, 68, 2) is a read-only copy and ``forehead_anchors`` (frame -> (7, 2)) the
    hand-placed forehead sets, shared by every request of the same ``version``.
    """

    mode: str
    mode_params: tuple  # sorted (key, value) pairs, hashable
    alpha: float
    beta: float
    method: str
    points: np.ndarray = field(compare=False, repr=False)
    forehead_anchors: dict = field(compare=False, repr=False)
    version: int = 0
    warmup: int = WARMUP
    compare_mba: bool = False
    # Keyframed parameters of the mode: ((param, ((frame, value, ramp), ...)), ...); the
    # keyed parameter's entry in ``mode_params`` is then its farthest key's value.
    keyframes: tuple = ()
    # Frames whose landmarks the user corrected (the track smoother weighs them more).
    corrected: tuple = field(default=(), compare=False, repr=False)
    # Confidences and shot cuts (``app.workers.track.TrackInfo``; None: full confidence
    # where a face is), shared by every request of the same ``version``.
    track: object = field(default=None, compare=False, repr=False)
    # Analysis still running: the preview smooths the first ``analysed`` frames causally
    # (``app.workers.provisional``) instead of the export's zero-lag smoothing.
    provisional: bool = False
    analysed: int = field(default=-1, compare=False)

    def mode_key(self) -> tuple:
        return (self.mode, self.mode_params, self.version, self.keyframes, self.provisional)

    def edit_weight(self, n: int) -> np.ndarray | None:
        """(n,) per-frame edit weight of the keyframes (None when nothing is keyed)."""
        if not self.keyframes:
            return None
        from tssw.keyframes import edit_weight

        w = np.ones(n)
        for param, keys in self.keyframes:
            w *= edit_weight(self.mode, param, keys, n)
        return w

    def warp_key(self) -> tuple:
        return self.mode_key() + (self.alpha, self.beta, self.method)

    def output_key(self) -> tuple:
        """What the edited frames depend on: :meth:`warp_key` without alpha and beta when
        the method's warper does not use them (the per-frame MBA of ``smooth``, the default,
        and ``mba``), so moving those sliders there re-renders nothing."""
        from tssw.pipeline import method_spec

        solver = (self.alpha, self.beta) if method_spec(self.method)[1] != "mba" else ()
        return self.mode_key() + (self.method, *solver)


@dataclass(frozen=True)
class FrameRequest:
    """Show frame ``t``; compute its preview when ``preview`` is given."""

    t: int
    preview: PreviewSpec | None = None
    issued: float = 0.0  # time.perf_counter() on the GUI thread, for latency figures


def mode_report(mode) -> dict:
    """The mode's ``report()`` (the fold guard's note, the retiming's) plus, for a retimed
    source, copies of its time-warp path: ``retime_map`` (T,) int, the source frame of
    every target frame, and ``retime_ok`` (T,) bool, both faces present. Safe to hand to
    the GUI thread."""
    rep = dict(mode.report()) if hasattr(mode, "report") else {}
    path, ok = getattr(mode, "map", None), getattr(mode, "ok", None)
    if path is not None and ok is not None:
        rep["retime_map"] = np.array(path, dtype=np.int64)
        rep["retime_ok"] = np.array(ok, dtype=bool)
    return rep


def method_clip(spec: PreviewSpec, size: tuple[int, int], fps) -> Clip:
    """The clip the mode sees under the spec's method, exactly as the export's
    (``tssw.pipeline.prepare_clip`` on the same sequence: confidences, cuts, corrections,
    fades; :func:`app.workers.track.track_clip`), keyframe weights multiplied in."""
    from types import SimpleNamespace

    from app.workers.track import track_clip

    n = len(spec.points)
    info = SimpleNamespace(path="", width=int(size[1]), height=int(size[0]), frame_count=n,
                           fps=fps)  # fmt: skip
    return track_clip(spec, info)[0]


def new_warper(spec: PreviewSpec, size: tuple[int, int], level: int = 6, method=None):
    """The ``tssw.Warper`` of a render method (``tssw.pipeline.METHODS``)."""
    from tssw.pipeline import method_spec
    from tssw.warp import Warper

    _, wmethod, motion = method_spec(method or spec.method)
    return Warper(size[0], size[1], level, spec.alpha, spec.beta, wmethod,
                  motion_compensation=motion)  # fmt: skip


def spec_sequence(info: ClipInfo, spec: PreviewSpec, identify: bool = True):
    """The ``tssw.landmarks.sequence.LandmarkSequence`` of the spec (landmarks with edits,
    forehead points propagated, confidences, cuts): what ``tssw render`` would read.
    ``identify`` hashes the clip into its identity (for a landmarks file)."""
    from app.workers.track import track_sequence

    return track_sequence(info, spec, identify=identify)


def snapshot_points(project) -> tuple[np.ndarray, dict]:
    """A read-only copy of the landmarks with edits (T, 68, 2) and the forehead anchors."""
    pts = project.all_landmarks()
    pts.setflags(write=False)
    return pts, {t: np.array(p) for t, p in project.forehead_edits.items()}
