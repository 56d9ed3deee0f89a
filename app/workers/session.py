"""The controller between the project model, the workers and the views.

It opens clips, starts the landmark and warp analyses, turns every model change into a
preview request (newest wins) and routes results back to the views. No engine work runs
here: it all happens in :mod:`app.workers.engine` / :mod:`app.workers.analysis` on worker
threads, and the landmark analysis in a child process (:mod:`app.workers.analysis_process`),
whose messages reach the model at most every :data:`ANALYSIS_APPLY_S`.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from PySide6.QtCore import QObject, QThreadPool, QTimer, Signal
from PySide6.QtGui import QUndoStack

from app.project.model import Project
from app.workers import analysis, analysis_process, detector
from app.workers.engine import FrameRequest, PreviewSpec, mode_kwargs, snapshot_points
from app.workers.render import RenderService
from app.workers.retrack import Retracker
from app.workers.session_analysis import ANALYSIS_APPLY_S, AnalysisWork  # noqa: F401 (re-exported)
from app.workers.session_background import BackgroundWork
from app.workers.threads import PreviewService, start_generator, wait_for
from app.workers.track import TrackInfo

#: Playhead moves closer together than this are a scrub: previews wait until it rests.
SCRUB_GAP_S = 0.25
#: After a request the curves' analysis waits this long for the user to stop.
INTERACTIVE_S = 0.5


def _settings(spec) -> tuple:
    """What a preview shows besides the landmarks (a provisional one stays valid when only
    more landmarks arrived)."""
    return (spec.mode, spec.mode_params, spec.alpha, spec.beta, spec.method, spec.keyframes,
            spec.compare_mba, spec.provisional)  # fmt: skip


class Session(AnalysisWork, BackgroundWork, QObject):
    """Signals
    -------
    frame_shown(int, object, object) : (t, original, edited or None) to display.
    preview_shown(object, object) : (request, PreviewResult) applied to the views.
    analysis_progress(int, int) : landmark analysis (done, total).
    message(str, str) : (title, text) for the user.
    status(str) : a short status-bar text.
    proxy_status(str) : what the scrub proxy of a long-GOP clip is doing ("" for none).
    proxy_progress(int, int) : the proxy being made (done, total), from its worker.
    """

    frame_shown = Signal(int, object, object)
    preview_shown = Signal(object, object)
    analysis_progress = Signal(int, int)
    analysis_done = Signal()
    warp_done = Signal()
    message = Signal(str, str)
    status = Signal(str)
    proxy_status = Signal(str)
    proxy_progress = Signal(int, int)
    warp_started = Signal()
    warp_value = Signal(object)

    def __init__(self, project: Project | None = None, parent: QObject | None = None) -> None:
        super().__init__(parent)
        # dlib's predictor load holds the GIL ~0.5 s on any thread: done once per process
        # here, before the window shows, instead of freezing the GUI at each analysis.
        detector.preload()
        # The landmark analysis runs in a child process (it held the GIL the GUI thread
        # needs), started a second from now: after the window's first paint (they shared
        # the cores), loaded (dlib) by the time a clip is open. An analysis asked for
        # earlier starts it at once.
        QTimer.singleShot(1000, self, analysis_process.start)
        self._analysis_job = None
        pool = QThreadPool.globalInstance()
        # The frame and preview workers hold two pool threads for the session's life;
        # analyses, opening and exports need their own, whatever the core count.
        pool.setMaxThreadCount(max(pool.maxThreadCount(), 6))
        self.project = project or Project(self)
        self.undo = QUndoStack(self)
        self.preview = PreviewService(self)
        self.preview.frame_ready.connect(self._on_frame)
        self.preview.preview_ready.connect(self._on_preview)
        self.preview.failed.connect(self.status)
        self.preview.crashed.connect(lambda text: self.message.emit("Preview stopped", text))
        self.compare_mba = False
        self.warmup = 8
        self.analysis_worker = None
        self.warp_worker = None
        self.open_worker = None
        self.source_worker = None
        self.retracker = Retracker(self)
        self.proxy_worker = None
        self._proxy_cancel = threading.Event()
        self.proxy_in_use = False
        # Edited frames rendered ahead of the playhead; playback shows them when cached.
        self.render = RenderService(self)
        self.render.failed.connect(lambda text: self.status.emit(f"render cache: {text}"))
        self.playing = False  # set by the window's playback: cached frames skip previews
        self._played_t = -1  # the last frame shown while playing
        self.exporting = False  # rendering ahead waits while an export runs
        self._warp_resume = False  # the curves' run was stopped by an export
        self._render_timer = QTimer(self, singleShot=True, interval=400)
        self._last_move = (-1, 0.0)  # (frame, time) of the last playhead move
        self._scrub_timer = QTimer(self, singleShot=True, interval=int(1e3 * SCRUB_GAP_S))
        self._scrub_timer.timeout.connect(self._scrub_rested)
        self._render_timer.timeout.connect(self.start_render)
        self._open_serial = 0
        self._open_request: tuple = ("", False, None)
        self.original: np.ndarray | None = None
        self.original_t = -1  # the frame ``original`` shows
        self.result = None  # the PreviewResult on screen
        self._spec_cache: tuple[int, tuple, PreviewSpec] | None = None
        self.last_latency_ms = {"frame": np.nan, "preview": np.nan, "preview_full": np.nan}
        self._last_answered = None
        self._result_spec: PreviewSpec | None = None  # the spec ``result`` was computed for
        self._missing = ""
        # Until this time (perf_counter) the user is moving something: the curves' warp
        # analysis waits, so the cores go to the frames and previews asked for.
        self._interactive_until = 0.0
        self._warp_run_key = self._warp_done_key = None  # output keys of the curves
        p = self.project
        p.frame_changed.connect(lambda _: self.request())
        p.frame_changed.connect(self._render_follows)
        p.range_changed.connect(self._render_timer.start)
        p.params_changed.connect(self._on_params)
        p.edits_changed.connect(lambda _: self._on_params())
        p.landmarks_changed.connect(self._on_landmarks)
        self._warp_timer = QTimer(self, singleShot=True, interval=700)
        self._warp_timer.timeout.connect(self.start_warp_analysis)
        self._analysis_items: list = []  # messages of the analysis not yet applied
        self._analysis_applied_at = -1e9
        self._analysis_timer = QTimer(self, singleShot=True)
        self._analysis_timer.timeout.connect(self._apply_analysis)

    # ---- clips -------------------------------------------------------------------------
    def open(self, path: str, analyse: bool = True, then=None) -> None:
        """Open a clip in the background; the current project is untouched until it is
        ready. Emits ``open_started(path)`` now and ``opened(path, ok)`` when done; on
        failure a message says why. ``then()`` runs once the new clip is in the project,
        before the analysis starts (opening a project applies its file there). A newer
        ``open`` abandons an older one still running."""
        self._abandon_open()
        self._open_serial += 1
        serial, path = self._open_serial, str(path)
        self._open_request = (path, analyse, then)
        self.open_started.emit(path)
        self.status.emit(f"opening {path}...")
        self.open_worker = start_generator(
            analysis.open_for_editing,
            path,
            on_yield=lambda item: self._on_open_item(serial, item),
            on_error=lambda exc: self._open_failed(serial, f"{type(exc).__name__}: {exc}"),
            on_done=lambda: self._open_done(serial),
        )

    open_started = Signal(str)
    opened = Signal(str, bool)

    @property
    def opening(self) -> bool:
        return self.open_worker is not None

    def _abandon_open(self) -> None:
        # The index build cannot be interrupted: let it finish, its result is dropped
        # (and its reader closed) by the serial check in _on_open_item.
        self._open_serial += 1
        self.open_worker = None

    def _on_open_item(self, serial: int, item) -> None:
        if serial != self._open_serial:
            if item[0] == "opened":
                item[2].close()
                item[3].close()
            return
        if item[0] == "error":
            self._open_failed(serial, item[1])
            return
        _, info, computer, frames = item
        path, analyse, then = self._open_request
        self.stop_workers()
        self.undo.clear()
        self.original, self.original_t, self.result = None, -1, None
        self._result_spec = self._warp_done_key = None
        self.render.reset()
        self.proxy_in_use = False
        self.project.set_clip(info)
        self.preview.start(computer, frames)
        self.request()
        self.start_proxy(info.path)
        if then is not None:
            then()
        if analyse:
            self.start_analysis()
        self.opened.emit(path, True)

    def _open_failed(self, serial: int, text: str) -> None:
        if serial == self._open_serial:
            self.message.emit("Cannot open this file", text)
            self.opened.emit(self._open_request[0], False)

    def _open_done(self, serial: int) -> None:
        if serial == self._open_serial:
            self.open_worker = None

    def use_source(self, path: str) -> None:
        """Make ``path`` the replacement mode's source clip once a worker has checked that
        it is a usable video (a message says why not; the project is then untouched)."""
        path = str(path)

        def checked(item) -> None:
            if item[0] == "error":
                self.message.emit("Cannot use this clip as the source", item[1])
            else:
                self.project.set_mode_param("source", path, "replacement")

        self.source_worker = start_generator(
            analysis.probe_clip,
            path,
            on_yield=checked,
            on_error=lambda exc: self.message.emit("Cannot use this clip", str(exc)),
            on_done=lambda: setattr(self, "source_worker", None),
        )

    def close(self) -> None:
        worker = self.open_worker
        self._abandon_open()
        if worker is not None:
            wait_for(worker, 30_000)
        self.stop_workers()
        self.render.close()

    def stop_workers(self) -> None:
        self._warp_timer.stop()
        self._render_timer.stop()
        self.render.stop_rendering()
        self.retracker.stop()
        self._proxy_cancel.set()
        if self._analysis_job is not None:
            self._analysis_job.cancel()
        for name in ("analysis_worker", "warp_worker", "source_worker", "proxy_worker"):
            worker = getattr(self, name)
            if worker is not None:
                worker.quit()
                wait_for(worker)
                setattr(self, name, None)
        self._drop_analysis_items()
        self.preview.stop()

    @property
    def busy(self) -> bool:
        return self.retracker.running or any(
            w is not None for w in (self.analysis_worker, self.warp_worker, self.open_worker)
        )

    thumbnail_ready = Signal(int, object)

    # ---- preview requests ----------------------------------------------------------------
    def spec(self) -> PreviewSpec | None:
        """Snapshot of everything the preview depends on (None before any landmarks)."""
        p = self.project
        if p.info is None or not p.analysed.any():
            return None
        values = dict(p.mode_params[p.mode])
        keyframes = []
        for (mode, param), _ in sorted(p.keyframes.items()):
            if mode == p.mode:
                from tssw.keyframes import keyed_mode_value

                keys = tuple(p.keys(mode, param))
                values[param] = keyed_mode_value(mode, param, keys)
                keyframes.append((param, keys))
        params, keyframes = tuple(sorted(values.items())), tuple(keyframes)
        # While the analysis runs the preview is provisional (causal smoothing of the
        # frames analysed so far, which lead the clip: the analysis streams in order).
        provisional = self.analysis_worker is not None
        analysed = int(np.argmin(p.analysed)) if provisional and not p.analysed.all() else -1
        key = (p.version, (p.mode, params, p.alpha, p.beta, p.method, self.warmup,
                           self.compare_mba, keyframes, provisional, analysed))  # fmt: skip
        if self._spec_cache is not None and self._spec_cache[:2] == key:
            return self._spec_cache[2]
        points, forehead = snapshot_points(p)
        spec = PreviewSpec(
            p.mode, params, p.alpha, p.beta, p.method, points, forehead, p.version,
            self.warmup, self.compare_mba, keyframes,
            tuple(int(t) for t in p.corrected_frames()), TrackInfo.of_project(p),
            provisional, analysed,
        )  # fmt: skip
        self._spec_cache = (*key, spec)
        return spec

    def missing_input(self) -> str:
        """What the current mode lacks to edit anything ("" when nothing): makeup without a
        template photo, replacement without a source clip."""
        p = self.project
        try:
            mode_kwargs(p.mode, p.mode_params[p.mode])
        except ValueError as exc:
            return str(exc)
        return ""

    def request(self) -> None:
        p = self.project
        if p.info is None:
            return
        t = p.current_frame
        missing = self.missing_input()
        if missing:
            # Nothing to preview: show the unedited frame, never the last mode's edit.
            self.result = None
            spec = None
        else:
            spec = self.spec() if p.analysed[t] else None
        if missing != self._missing:
            self._missing = missing
            self.input_missing.emit(missing)
        if spec is not None and self.playing and self.render.frame(t) is not None:
            spec = None  # playing a rendered frame: only the original is needed
        now = time.perf_counter()
        self._interactive_until = now + INTERACTIVE_S
        if spec is not None and t == self.original_t and self.original is not None:
            # A parameter moved on the frame on screen: no need to fetch the frame again.
            self._scrub_timer.stop()
            if self._shown_is(spec, t):
                # Nothing the edited frame depends on changed: it is already the answer.
                self._last_answered = FrameRequest(t, spec, now)
                self.last_latency_ms["preview"] = 0.0
                return
            self.preview.request_preview(FrameRequest(t, spec, now))
            return
        last_t, last = self._last_move
        if t != last_t:
            self._last_move = (t, now)
            if spec is not None and not self.playing and now - last < SCRUB_GAP_S:
                # A scrub or a held arrow key: frames only, so the cores go to showing
                # them; the preview follows once the playhead rests (or shows cached).
                self.preview.request(FrameRequest(t, None, now))
                self._scrub_timer.start()
                return
        self._scrub_timer.stop()
        self.preview.request(FrameRequest(t, spec, now))

    def _shown_is(self, spec: PreviewSpec, t: int) -> bool:
        """True when the preview on screen is frame ``t`` rendered as ``spec`` renders it."""
        r, done = self.result, self._result_spec
        if r is None or r.t != t or done is None or done.compare_mba != spec.compare_mba:
            return False
        final = r.per_frame or r.reused_state or r.warmup >= spec.warmup
        return final and done.output_key() == spec.output_key()

    def _scrub_rested(self) -> None:
        p = self.project
        if p.info is None:
            return
        t = p.current_frame
        spec = self.spec() if p.analysed[t] else None
        if spec is not None:
            self.preview.request_preview(FrameRequest(t, spec, time.perf_counter()))

    input_missing = Signal(str)

    def _on_params(self) -> None:
        if self.analysis_worker is None:
            # Lookups miss at once; rendering resumes once the user settles on a value.
            self.render.retarget(self.spec())
            self._render_timer.start()
        self.request()
        if self.analysis_worker is None:
            self._warp_timer.start()  # debounced: restart the curves after the user stops

    def _on_landmarks(self, a: int, b: int) -> None:
        # While the analysis streams in, only a change of the shown frame matters; after
        # it (a re-track, an undo) any change makes the preview on its way stale.
        if self.analysis_worker is None and self.project.info is not None:
            self.render.retarget(self.spec())
            self._render_timer.start()
        if a <= self.project.current_frame < b or self.result is None:
            self.request()
        elif self.analysis_worker is None:
            self.request()

    def set_compare_mba(self, on: bool) -> None:
        self.compare_mba = bool(on)
        self.request()

    def _on_frame(self, request: FrameRequest, frame: np.ndarray) -> None:
        if request.t != self.project.current_frame:
            return  # the user has moved on
        self.last_latency_ms["frame"] = 1e3 * (time.perf_counter() - request.issued)
        self.original, self.original_t = frame, request.t
        keep = self.result is not None and self.result.t == request.t
        edited = self.result.edited if keep else self.render.frame(request.t)
        spec = request.preview
        if edited is None and self.playing and spec is not None and spec.provisional:
            # Playing while the clip is analysed (nothing is rendered ahead yet): this
            # frame is shown with its preview, edited, when that arrives (_on_preview).
            return
        self._played_t = request.t
        self.frame_shown.emit(request.t, frame, edited)

    def _on_preview(self, request: FrameRequest, result) -> None:
        if self._missing:
            return
        if self.playing and result.provisional:
            self._play_provisional(request, result)
            return
        if request.t != self.project.current_frame:
            return
        current = self.spec()
        if current is not None and request.preview is not None and request.preview != current:
            if not (result.provisional and current.provisional
                    and _settings(request.preview) == _settings(current)):  # fmt: skip
                return  # stale parameters: a newer request is on its way
            # only more landmarks arrived: a causal frame does not depend on them
        latency = 1e3 * (time.perf_counter() - request.issued)
        if request is not self._last_answered:
            self._last_answered = request
            self.last_latency_ms["preview"] = latency  # the first (fast) stage
        if result.warmup >= self.warmup or result.reused_state:
            self.last_latency_ms["preview_full"] = latency
        self.result, self._result_spec = result, request.preview
        self.preview_shown.emit(request, result)

    def _play_provisional(self, request: FrameRequest, result) -> None:
        """Playing while the clip is analysed: nothing is rendered ahead yet, so frames are
        shown with their (causal, provisional) previews as these arrive, edited, even a
        frame or two behind the playhead; fewer frames a second, none unedited. A causal
        preview of frame t only depends on frames <= t, so one made before the latest
        chunk of landmarks arrived is still right."""
        current, spec = self.spec(), request.preview
        if current is None or spec is None or _settings(spec) != _settings(current):
            return  # the user changed a parameter: a newer request is on its way
        if request.t <= self._played_t or request.t > self.project.current_frame:
            return  # never backwards
        self._played_t = request.t
        self.result, self._result_spec = result, spec
        if request is not self._last_answered:
            self._last_answered = request
            self.last_latency_ms["preview"] = 1e3 * (time.perf_counter() - request.issued)
        edited = result.edited if result.P is not None else None
        original = result.frame if result.frame is not None else result.edited
        self.frame_shown.emit(result.t, original, edited)
        if request.t == self.project.current_frame:
            self.preview_shown.emit(request, result)
