"""The editor's one door to the engine: open clips, build modes, compute previews.

Everything here runs on worker threads (opening a clip too: the reader decodes the whole
stream once to index its frames) and uses only ``tssw``'s public API. The preview of frame ``t`` follows the pipeline's per-frame
order (``mode.targets`` -> ``mode.source_image`` -> ``Warper`` -> ``mode.composite``), but
TSSW is warmed up from a short window before ``t`` (MBA at ``t - warmup``, TSSW steps to
``t``) instead of from the first frame, so a slider move costs a few solves, not a clip.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from app.project.model import ClipInfo
from app.workers.spec import (  # noqa: F401 - the engine's API, re-exported
    WARMUP,
    FrameRequest,
    PreviewSpec,
    clip_forehead,
    make_mode,
    method_clip,
    mode_kwargs,
    mode_report,
    new_warper,
    open_clip,
    snapshot_points,
    spec_sequence,
)
from tssw.errors import TsswError
from tssw.modes.base import Clip, GeometricMode, warp_rows

#: A preview stage (see ``PreviewComputer.plan``): the fold guard's limit from the frame
#: alone, before the export's temporally coherent one (which evaluates the guard on the
#: frames around: ~25 frames, ~150 ms at 720p on a newly prepared mode).
FAST_GUARD = -1
# Compute budget of the first (fast) preview stage: the 50 ms slider-to-preview target
# less ~10 ms of request dispatch and display measured by app.bench_responsiveness.
BUDGET_MS = 40.0


@dataclass
class PreviewResult:
    """A computed preview of frame ``t``.

    Attributes
    ----------
    edited, mba : (H, W, 3) uint8 BGR; ``mba`` (per-frame MBA) only when asked for.
    Q, P : (68 + F, 2) detected points and the mode's targets (None without a face).
    field : (2, H, W) float32 backward displacement (dx, dy) of the final step.
    stats : the warper's stats of the final step.
    warmup : TSSW frames behind this result (0: MBA at ``t``); with ``reused_state`` the
        previous frame's state was continued, which had ``warmup`` frames behind it. A
        per-frame method (``per_frame``) needs none and reports the full warm-up.
    compute_ms : time spent in the worker.
    """

    t: int
    edited: np.ndarray
    mba: np.ndarray | None
    Q: np.ndarray | None
    P: np.ndarray | None
    field: np.ndarray | None
    stats: dict
    warmup: int
    compute_ms: float
    reused_state: bool = False
    per_frame: bool = False  # a per-frame method (the default): no warm-up exists
    provisional: bool = False  # causal track of a clip still being analysed
    frame: np.ndarray | None = None  # the frame it edited (shown beside it when playing)
    fast_guard: bool = False  # the first stage: the guard's own-frame limit (FAST_GUARD)
    report: dict | None = None  # mode_report() after this frame (guard note, retiming)


class PreviewComputer:
    """Lives on the preview worker: owns a reader, the prepared mode and warm warper state.

    Parameters
    ----------
    reader : the engine's reader of the clip (from :func:`open_clip`; closed by ``close``).
    info : its ClipInfo.
    """

    def __init__(self, reader, info: ClipInfo, level: int = 6) -> None:
        self.reader, self.info = reader, info
        # Set by the preview service: frames the frame worker decodes (see SharedFrames).
        self.shared_frames = None
        self.level = level
        self._mode = None
        self._mode_key = None
        self._warper = None
        self._warp_key = None
        self._last_t = -10
        self._last_full = False
        self._last_warmup = 0
        self._clip: Clip | None = None
        self._track_key = None
        self._track = None
        self._causal = None  # CausalTrack while the clip is being analysed
        self._prov = None  # (settings..., frames analysed) of the mode prepared provisionally
        self._per_frame_warpers: dict = {}  # (method, alpha, beta, level) -> Warper
        # Measured costs (ms) of one warm-up step and of the final step, for plan().
        self._step_ms = np.nan
        self._final_ms = np.nan

    def close(self) -> None:
        self.reader.close()

    def frame(self, t: int) -> np.ndarray:
        """Frame ``t``: from the frame worker when it has (or is decoding) it, else read."""
        shared = self.shared_frames  # the GUI thread drops it when a proxy shows frames
        if shared is not None:
            frame = shared.get(t)
            if frame is not None:
                return frame
        return self.reader.frame(t)

    # ---- preview -----------------------------------------------------------------------
    def _prepare(self, spec: PreviewSpec, t: int = -1):
        from tssw.pipeline import method_spec

        # the mode is prepared on the clip it will edit: the smoothed or the raw track
        key = (spec.mode_key(), method_spec(spec.method)[0])
        if self._mode_key != key and self._provisional_covers(spec, t):
            return self._mode, self._clip
        if self._mode_key != key:
            if self._mode is not None and hasattr(self._mode, "close"):
                self._mode.close()
            self._mode, self._mode_key = None, None
            self._clip = self._track_clip(spec)
            mode = make_mode(spec.mode, dict(spec.mode_params))
            mode.prepare(self._clip)
            self._mode, self._mode_key = mode, key
            n = len(spec.points)
            upto = (spec.analysed if spec.analysed >= 0 else n) if spec.provisional else 0
            self._prov = (spec.mode, spec.mode_params, spec.keyframes, spec.method, upto)
            self._warp_key = None
        return self._mode, self._clip

    def _provisional_covers(self, spec: PreviewSpec, t: int) -> bool:
        """While the clip is analysed each chunk of landmarks makes a new spec; the mode
        prepared on an earlier chunk's causal track still serves frame ``t`` when that
        chunk reached a second past ``t`` (the fold guard looks that far around) and no
        earlier landmark changed: a causal track's past does not change as frames arrive.
        Keeping it keeps the mode's per-frame caches (the guard's scales) warm."""
        prov = self._prov
        if not spec.provisional or prov is None or self._mode is None or t < 0:
            return False
        *settings, upto = prov
        if tuple(settings) != (spec.mode, spec.mode_params, spec.keyframes, spec.method):
            return False
        margin = max(1, int(round(float(self.info.fps))))
        causal = self._causal
        return t + margin < upto and causal is not None and causal.unchanged(spec.points, upto)

    def _track_clip(self, spec: PreviewSpec) -> Clip:
        """:func:`method_clip`, the smoothed track cached per landmark version and method;
        while the clip is being analysed, the causal track of the frames analysed so far
        (for the smoothing methods; the others use the raw track anyway)."""
        from tssw.pipeline import method_spec

        key = (spec.version, spec.method, spec.mode_key()[3], spec.provisional)
        if self._track_key != key:
            size = (self.info.height, self.info.width)
            if spec.provisional and method_spec(spec.method)[0]:
                if self._causal is None:
                    from app.workers.provisional import CausalTrack

                    self._causal = CausalTrack(float(self.info.fps))
                self._track = self._causal.clip(spec, size)
            else:
                self._track = method_clip(spec, size, self.info.fps)
            self._track_key = key
        return self._track

    def _new_warper(self, spec: PreviewSpec, method: str):
        """A warper in its initial state. A per-frame method's is reused (reset) across
        previews: a new one rebuilt its lattice's dense bases (~5 ms at 720p) for each
        slider value; reset leaves nothing of the last frame (its outputs are new arrays)."""
        from tssw.pipeline import method_spec

        if method_spec(method)[1] == "tssw":
            return new_warper(spec, (self.info.height, self.info.width), self.level, method)
        key = (method, spec.alpha, spec.beta, self.level)
        cached = self._per_frame_warpers.get(key)
        if cached is None:
            cached = new_warper(spec, (self.info.height, self.info.width), self.level, method)
            if len(self._per_frame_warpers) >= 2:  # the method's and MBA's for comparison
                self._per_frame_warpers.clear()
            self._per_frame_warpers[key] = cached
        cached.reset()
        return cached

    def _step(self, mode, clip, warper, t: int, frame: np.ndarray | None, final: bool):
        """One pipeline step on frame ``t``; returns (edited, field, Q, P) when ``final``.

        A warm-up step (not ``final``) only advances the TSSW state (``Warper.step``: no
        surfaces, no remap, and no decoding where the mode's source points need no pixels).
        """
        Q = clip.control_points(t)
        P = mode.targets(t, Q)
        if clip.weight is not None and clip.weight[t] < 1.0:
            P = Q + clip.weight[t] * (P - Q)  # a keyframed parameter, as the export does
        rows = warp_rows(len(P))
        warps = getattr(mode, "warps", True)
        if not final:
            if not warps:
                return None
            S = warmup_source_points(mode, Q, t)
            if S is None:  # a mode whose source points come with its source pixels
                S = mode.source_image(t, self.frame(t))[1]
            try:
                warper.step(S[rows], P[rows])
            except ValueError:  # every target outside the frame: the pipeline resets
                warper.reset()
            return None
        if frame is None:
            frame = self.frame(t)
        image, S = mode.source_image(t, frame)
        warped, fld = image, None
        if warps:
            try:
                warped, fld = warper.warp(image, S[rows], P[rows])
            except ValueError:  # every target outside the frame: the pipeline leaves it be
                warper.reset()
                return frame, None, Q, P
        return mode.composite(t, frame, warped, Q, P), fld, Q, P

    def _continues(self, spec: PreviewSpec, t: int) -> bool:
        """True when frame ``t`` directly follows the fully warmed state we hold."""
        return self._warp_key == spec.warp_key() and self._last_full and self._last_t + 1 == t

    def plan(self, request: FrameRequest) -> list[int]:
        """Warm-up lengths to compute for ``request``, in order.

        First the longest warm-up that fits the latency budget (from the measured cost of
        a warm-up step and of the final step), then the full ``spec.warmup`` when that
        was shorter: a slider drag sees a fast preview at once and the exact one as soon
        as the user pauses (the worker drops the second stage if a newer request came).
        """
        spec = request.preview
        from tssw.pipeline import method_spec

        if method_spec(spec.method)[1] != "tssw":
            # No state to warm up. A mode just (re)prepared, e.g. for a new slider value,
            # has none of its fold guard's per-frame limits yet: the frame's own first, the
            # export's temporally coherent limit right after (FoldGuard.scales: the frames
            # it limited so far).
            # The same on a frame whose coherent limit is not known yet (a new frame).
            try:
                mode, _ = self._prepare(spec, request.t)
            except (TsswError, ValueError, OSError):
                return [0]  # the preview stage reports it
            guard = _coherent_guard(mode)
            if guard is not None and spec.provisional:
                # A provisional frame (said so in the status line) is replaced by the
                # export's frame once the analysis ends: the frame's own limit is enough.
                # The coherent one checks ~25 frames around, 7.5 fps of playback at most.
                return [FAST_GUARD]
            if guard is not None and request.t not in getattr(guard, "scales", {}):
                return [FAST_GUARD, 0]
            return [0]
        if self._continues(spec, request.t):
            return [spec.warmup]
        if np.isfinite(self._step_ms) and np.isfinite(self._final_ms):
            fast = (BUDGET_MS - self._final_ms) / max(self._step_ms, 1e-3)
            fast = int(np.clip(fast, 0, spec.warmup))
        else:
            fast = 0  # nothing measured yet: MBA alone is the cheapest first answer
        return [fast, spec.warmup] if fast < spec.warmup else [spec.warmup]

    def preview(self, request: FrameRequest, warmup: int | None = None) -> PreviewResult:
        """Compute frame ``request.t`` with ``warmup`` TSSW steps before it (MBA first)."""
        t0 = time.perf_counter()
        spec, t = request.preview, request.t
        warmup = spec.warmup if warmup is None else warmup
        from tssw.pipeline import method_spec

        per_frame = method_spec(spec.method)[1] != "tssw"
        fast = per_frame and warmup == FAST_GUARD
        if per_frame:
            warmup = 0  # a per-frame warp: frame t alone is what the export renders
        frame = self.frame(t)
        mode, clip = self._prepare(spec, t)
        if fast:
            mode = _own_frame_guard(mode, clip)
        has_face = clip.has_face()
        if not has_face[t]:
            self._warp_key = None
            return PreviewResult(t, frame, None, None, None, None, {}, 0, _ms(t0),
                                 provisional=spec.provisional, frame=frame)  # fmt: skip
        # The warm-up window stops at the last face-less frame: the pipeline restarts
        # from MBA when a face returns, so the preview must too.
        start = t
        while start > 0 and t - start < warmup and has_face[start - 1]:
            start -= 1
        reused = self._continues(spec, t)
        if reused:  # playback or stepping forward: one step from the state we hold
            warper, start = self._warper, t
            warmup = self._last_warmup
        else:
            warper = self._new_warper(spec, spec.method)
            warmup = t - start
        t1 = time.perf_counter()
        for s in range(start, t):
            self._step(mode, clip, warper, s, None, final=False)
        t2 = time.perf_counter()
        edited, fld, Q, P = self._step(mode, clip, warper, t, frame, final=True)
        t3 = time.perf_counter()
        if t > start:
            self._step_ms = _ema(self._step_ms, 1e3 * (t2 - t1) / (t - start))
        self._final_ms = _ema(self._final_ms, 1e3 * (t3 - t2 + t1 - t0))
        stats = dict(warper.stats)
        self._warper, self._warp_key, self._last_t = warper, spec.warp_key(), t
        self._last_full = reused or warmup >= spec.warmup or start == 0 or not has_face[start - 1]
        self._last_warmup = warmup
        mba_img = None
        if spec.compare_mba:
            mba_warper = self._new_warper(spec, "mba")
            mba_img = self._step(mode, clip, mba_warper, t, frame, final=True)[0]
        report = mode_report(mode)
        if fast:  # the exact stage follows
            return PreviewResult(t, edited, mba_img, Q, P, fld, stats, 0, _ms(t0), False,
                                 provisional=spec.provisional, frame=frame,
                                 fast_guard=True, report=report)  # fmt: skip
        if per_frame:  # nothing is missing: report the full warm-up as done
            return PreviewResult(t, edited, mba_img, Q, P, fld, stats, spec.warmup, _ms(t0),
                                 False, per_frame=True, provisional=spec.provisional,
                                 frame=frame, report=report)  # fmt: skip
        return PreviewResult(t, edited, mba_img, Q, P, fld, stats, warmup, _ms(t0), reused,
                             provisional=spec.provisional, frame=frame,
                             report=report)  # fmt: skip


def _coherent_guard(mode):
    """The mode's fold guard when it makes its limit temporally coherent, else None."""
    guard = getattr(mode, "guard", None)
    return guard if getattr(guard, "edit", None) is not None and hasattr(guard, "reset") else None


def _own_frame_guard(mode, clip):
    """A shallow copy of a prepared mode whose fold guard limits each frame on its own
    (``FoldGuard.reset(clip)`` without the edit): the preview's fast first stage. The copy
    shares the prepared mode's read-only state, the guard's caches are its own."""
    import copy

    guard = _coherent_guard(mode)
    if guard is None:
        return mode
    fast = copy.copy(mode)
    fast.guard = copy.copy(guard)
    fast.guard.reset(clip)
    return fast


def warmup_source_points(mode, Q: np.ndarray, t: int) -> np.ndarray | None:
    """The points a warm-up step warps from, without any pixels: the frame's own points
    for a geometric mode, the aligned template's for makeup; None when only
    ``mode.source_image`` knows them (replacement reads the source clip's frame)."""
    if isinstance(mode, GeometricMode):
        return Q
    from tssw.modes import pose
    from tssw.modes.makeup import MakeupMode

    if isinstance(mode, MakeupMode) and getattr(mode, "template_points", None) is not None:
        return pose.apply(mode.align[t], mode.template_points)
    return None


def _ema(old: float, new: float, k: float = 0.3) -> float:
    return new if not np.isfinite(old) else (1 - k) * old + k * new


def _ms(t0: float) -> float:
    return 1e3 * (time.perf_counter() - t0)
