"""The session's background work besides previews: the render cache ahead of the playhead
and the per-frame warp analysis behind the curves (a mixin of :class:`app.workers.session.Session`,
which owns their signals; both pause while the user interacts and during an export)."""

from __future__ import annotations

import contextlib
import time

from app.workers import analysis
from app.workers.threads import start_generator


class BackgroundWork:
    """Render cache and warp analysis slots of the session (see the module docstring)."""

    # ---- render cache --------------------------------------------------------------------
    def _render_follows(self, t: int) -> None:
        """The playhead moved: rendering follows it. While the user scrubs or steps it
        pauses (the frame and preview workers need the cores) and resumes once they stop;
        during playback it runs on."""
        self.render.move(t)
        if not self.playing and self.analysis_worker is None:
            self.render.stop_rendering()
            self._render_timer.start()

    def set_exporting(self, on: bool) -> None:
        """While an export runs it has the cores: rendering ahead and the per-frame curves
        (both in this process, holding the GIL the GUI thread needs) stop, and resume after."""
        self.exporting = bool(on)
        if on:
            self._render_timer.stop()
            self.render.stop_rendering()
            self._warp_timer.stop()
            if self.warp_worker is not None:
                self._abandon_warp()
                self._warp_resume = True
        else:
            self._render_timer.start()
            if self._warp_resume:  # the curves were stopped for the export
                self._warp_resume = False
                self._warp_timer.start()

    def set_playing(self, on: bool) -> None:
        self.playing = bool(on)
        self._played_t = -1
        if on:
            self._render_timer.stop()
            self.start_render()

    def start_render(self) -> None:
        """Render the in/out range ahead of the playhead for the current parameters (after
        the landmark analysis, and once the user has settled on a value)."""
        p = self.project
        spec = self.spec()
        if spec is None or p.info is None or self.analysis_worker is not None:
            return
        if not self.playing and self._user_interacting():
            # Still scrubbing or dragging: building the renderer and its first frame
            # cannot be interrupted, so wait for the user to stop.
            self._render_timer.start()
            return
        if self.exporting:
            self.render.retarget(spec)
            return
        if self.missing_input():
            self.render.retarget(spec)  # nothing to render until the input is given
            return
        self.render.start(spec, p.info, p.in_point, p.out_point + 1, p.current_frame)

    # ---- warp analysis (per-frame curves) ------------------------------------------------
    def _abandon_warp(self) -> None:
        """Stop the curves' run without waiting for it (it stops at its next frame); its
        remaining messages are no longer wanted."""
        old, self.warp_worker = self.warp_worker, None
        for sig in (old.yielded, old.finished, old.errored):
            # an error of the abandoned run, after the window closed, reached a deleted
            # status signal ("Signal source has been deleted")
            with contextlib.suppress(RuntimeError, TypeError):
                sig.disconnect()
        old.quit()

    def start_warp_analysis(self) -> None:
        spec = self.spec()
        if (spec is not None and self.warp_worker is None
                and self._warp_done_key == spec.output_key()):  # fmt: skip
            return  # the curves are those of these parameters (alpha moved under MBA)
        if self.warp_worker is not None:
            self._abandon_warp()
        info = self.project.info
        if spec is None or info is None or self.analysis_worker is not None:
            return
        if self.exporting:
            self._warp_resume = True  # after the export
            return
        if self._user_interacting():
            self._warp_timer.start()  # its set-up cannot pause: after the user stops
            return
        if self.missing_input():
            return  # the mode cannot edit anything yet: no curves to compute
        self.warp_started.emit()
        self._warp_run_key = spec.output_key()
        self.warp_worker = start_generator(
            analysis.warp_analysis,
            spec,
            (info.height, info.width),
            float(info.fps),
            6,
            self._user_interacting,
            on_yield=self._on_warp_item,
            on_error=lambda exc: self.status.emit(f"warp analysis: {exc}"),
            on_done=self._warp_finished,
        )

    def _on_warp_item(self, item) -> None:
        if item[0] == "warp":  # not the "paused" beats
            self.warp_value.emit(item)

    def _warp_finished(self) -> None:
        self.warp_worker = None
        self._warp_done_key = self._warp_run_key
        self.warp_done.emit()

    def _user_interacting(self) -> bool:
        """True while the user moves the playhead or a parameter (called off the GUI
        thread: reads one float)."""
        return time.perf_counter() < self._interactive_until
