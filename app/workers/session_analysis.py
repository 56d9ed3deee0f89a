"""The session's landmark analysis and scrub proxy (a mixin of :class:`app.workers.session.Session`,
which owns their signals and timers): the analysis runs in a child process
(:mod:`app.workers.analysis_process`) and its messages reach the project model together, at
most every :data:`ANALYSIS_APPLY_S`; a long-GOP clip gets an all-intra proxy for scrubbing."""

from __future__ import annotations

import threading
import time

import numpy as np

from app.workers import analysis, analysis_process
from app.workers.threads import start_generator, wait_for

#: The landmark analysis' messages reach the model at most this often, s: each chunk
#: (5 frames) repainted the timeline, curves, overlays and progress bar, and while the
#: workers hold the GIL each repaint's Python calls wait for it (issue 10: GUI stalls).
ANALYSIS_APPLY_S = 0.25


class AnalysisWork:
    """Landmark analysis and scrub proxy slots of the session (see the module docstring)."""

    # ---- landmark analysis ---------------------------------------------------------------
    def start_analysis(self) -> None:
        info = self.project.info
        if self.analysis_worker is not None:
            old, self.analysis_worker = self.analysis_worker, None
            old.yielded.disconnect()
            old.finished.disconnect()
            self._analysis_job.cancel()
            old.quit()
            wait_for(old)
        self._drop_analysis_items()
        self.project.cuts.clear()  # found again by this run
        self._analysis_job = job = analysis_process.AnalysisJob(
            info.path, None, self.project.face_track
        )
        self.analysis_worker = start_generator(
            job.messages,
            on_yield=self._on_analysis,
            on_error=lambda exc: self.message.emit("Landmark analysis failed", str(exc)),
            on_done=self._analysis_finished,
        )

    def _on_analysis(self, item) -> None:
        """Keep the analysis' message; they are applied together, at most every
        :data:`ANALYSIS_APPLY_S` (the first at once)."""
        self._analysis_items.append(item)
        if not self._analysis_timer.isActive():
            wait = self._analysis_applied_at + ANALYSIS_APPLY_S - time.perf_counter()
            self._analysis_timer.start(max(0, int(1e3 * wait)))

    def _drop_analysis_items(self) -> None:
        self._analysis_timer.stop()
        self._analysis_items = []

    def _apply_analysis(self) -> None:
        self._analysis_timer.stop()
        items, self._analysis_items = self._analysis_items, []
        if not items:
            return
        self._analysis_applied_at = time.perf_counter()
        progress, run = None, []  # run: consecutive "points" chunks, applied as one
        for item in items + [("end",)]:
            kind = item[0]
            if kind == "thumb":
                self.thumbnail = item[1:]
                self.thumbnail_ready.emit(*item[1:])
            elif kind == "progress":
                progress = item[1:]
            elif kind == "points" and (not run or item[1] == run[-1][1] + len(run[-1][2])):
                run.append(item)
            elif run:  # the end, or a chunk that does not follow the run
                self._apply_points(run)
                run = [item] if kind == "points" else []
        if progress is not None:
            self.analysis_progress.emit(*progress)

    def _apply_points(self, chunks: list) -> None:
        """Store consecutive "points" messages in the project as one change."""
        p, start = self.project, chunks[0][1]
        faces = [f for chunk in chunks for f in chunk[4]]
        p.faces[start : start + len(faces)] = faces
        for chunk in chunks:
            p.cuts.update(chunk[6])
        p.set_detected(
            start,
            np.concatenate([chunk[2] for chunk in chunks]),
            np.concatenate([chunk[3] for chunk in chunks]),
            point_confidence=np.concatenate([chunk[5] for chunk in chunks]),
        )

    def _analysis_finished(self) -> None:
        self._apply_analysis()  # the last chunks, now
        self.analysis_worker = None
        self.analysis_done.emit()
        self.request()  # the mode saw a partial clip so far (e.g. its neutral frame)
        self._warp_timer.start()
        self._render_timer.start()

    # ---- scrub proxy (long-GOP clips) ----------------------------------------------------
    def start_proxy(self, path: str) -> None:
        """Check the clip's GOP on a worker; a long one gets an all-intra proxy for the
        frames shown while scrubbing (made once, on the worker, then swapped in)."""
        self._proxy_cancel = cancel = threading.Event()
        serial = self._open_serial
        self.proxy_status.emit("")
        self.proxy_worker = start_generator(
            analysis.scrub_proxy,
            path,
            self.proxy_progress.emit,
            cancel,
            on_yield=lambda item: self._on_proxy(serial, item),
            on_error=lambda exc: self.status.emit(f"scrub proxy: {exc}"),
            on_done=lambda: serial == self._open_serial and setattr(self, "proxy_worker", None),
        )

    def _on_proxy(self, serial: int, item) -> None:
        if serial != self._open_serial:
            if item[0] == "proxy":
                item[1].close()
            return
        if item[0] == "making":
            self.preview.frames.prefetch = 16  # cache decoded frames around the playhead
            self.proxy_status.emit(f"long GOP ({item[1]} frames): making a scrub proxy...")
        elif item[0] == "proxy":
            self.preview.use_proxy(item[1])
            self.proxy_in_use = True
            self.proxy_status.emit(f"scrubbing on a proxy (clip GOP {item[2]} frames)")
            self.request()
        else:
            self.proxy_status.emit("")
            self.status.emit(item[1])
