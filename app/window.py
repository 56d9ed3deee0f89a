"""The main window: assembles the viewer, docks, timeline and status bar, and routes user
actions to the session and the undo stack. Views and panels own their own logic."""

from __future__ import annotations

import os

import numpy as np
from PySide6.QtCore import QByteArray, Qt, QTimer
from PySide6.QtWidgets import (
    QDockWidget,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QScrollArea,
    QVBoxLayout,
    QWidget,
)

from app import actions
from app.panels.editing import EditingPanel
from app.panels.keyframes import KeyframePanel
from app.panels.modes import ModePanel
from app.panels.retiming import RetimingPanel
from app.panels.solver import SolverPanel, ViewPanel
from app.project import files, undo
from app.views.curves import ClipCurves
from app.views.status_bar import StatusBar
from app.views.surfaces import SurfacePlots
from app.views.timeline import Timeline
from app.views.viewer import FrameViewer
from app.window_faces import FaceBoxActions
from app.window_files import IMAGE_EXT, VIDEO_EXT, FileActions
from app.window_layout import DEFAULT_SIZE, LayoutActions
from app.window_playback import PlaybackWiring
from app.window_queue import QueueActions
from app.window_transport import TransportActions
from app.workers.playback import Playback
from app.workers.provisional import PROVISIONAL
from app.workers.session import Session
from tssw.errors import TsswError

__all__ = ["DEFAULT_SIZE", "IMAGE_EXT", "VIDEO_EXT", "MainWindow"]


# Python's cyclic GC runs in whichever thread happens to allocate; collecting a Qt wrapper
# there destroys its QObject off the GUI thread, which deadlocked an export (the worker waited
# for the GIL inside ~QObject while the GUI thread held the GIL and waited for Qt's mutex;
# seen in CI). pyqtgraph's collector disables automatic GC and collects on a GUI-thread timer.
_GUI_THREAD_GC = None


def _collect_garbage_on_the_gui_thread() -> None:
    global _GUI_THREAD_GC
    if _GUI_THREAD_GC is None:
        from pyqtgraph.util.garbage_collector import GarbageCollector

        _GUI_THREAD_GC = GarbageCollector(interval=0.5)


AUTOSAVE_DELAY_MS = 3000


def timecode(t: int, fps) -> str:
    """Frame ``t`` (0-based) as HH:MM:SS:FF at ``fps`` (FF counts frames within the
    second, at the rate rounded to a whole number, as editors show it)."""
    per = max(1, round(float(fps)))
    secs = int(t / float(fps))
    ff = int(t - round(secs * float(fps))) if float(fps) else 0
    ff = min(max(ff, 0), per - 1)
    return f"{secs // 3600:02d}:{secs // 60 % 60:02d}:{secs % 60:02d}:{ff:02d}"


def _chosen_track(faces: dict, points: np.ndarray) -> int | None:
    """The id among ``faces`` whose points are the followed face's ``points`` (68, 2)."""
    best, best_d = None, 4.0  # px: the faces are unfiltered, the landmarks smoothed
    for tid, pts in faces.items():
        d = np.abs(np.asarray(pts) - points)
        d = d[np.isfinite(d)]
        if len(d) and d.mean() < best_d:
            best, best_d = tid, d.mean()
    return best


class MainWindow(FileActions, QueueActions, PlaybackWiring, TransportActions, FaceBoxActions,
                 LayoutActions, QMainWindow):  # fmt: skip
    """TSSW Studio's window. ``quiet=True`` collects messages in ``self.messages`` instead
    of showing modal boxes (for tests and scripted runs)."""

    def __init__(self, quiet: bool = False, allow_gl: bool = True) -> None:
        super().__init__()
        _collect_garbage_on_the_gui_thread()
        self.quiet = quiet
        self.messages: list[tuple[str, str]] = []
        self.setWindowTitle("TSSW Studio[*]")
        self.setAcceptDrops(True)
        self.session = Session(parent=self)
        self.project = p = self.session.project
        self.playback = Playback(p, self)

        self.viewer = FrameViewer()
        self.setCentralWidget(self.viewer)
        self.mode_panel = ModePanel(p, self.session.undo)
        self.retiming = RetimingPanel()  # the guard's note; replacement's time warp
        self.keyframe_panel = KeyframePanel(p, self.session.undo)
        self.solver_panel = SolverPanel(p, self.session.undo)
        self.view_panel = ViewPanel()
        self.edit_panel = EditingPanel(p)
        self.surfaces = SurfacePlots(allow_gl=allow_gl)
        self.timeline = Timeline(p, self.session.undo)
        self.curves = ClipCurves(p)
        self._docks()
        self._queue_dock()
        self._place_queue_dock()
        self.actions = actions.install(self)
        actions.name_undo_steps(self.actions, self.session.undo)
        self._status_bar()
        self._wire()
        self._wire_files()
        self._wire_playback()
        self._wire_face_box()
        # Each window autosaves to its own locked file, AUTOSAVE_DELAY_MS after the last
        # change (debounced: a slider drag writes once, when the user lets go).
        self.autosaver = files.Autosave()
        self.autosave_timer = QTimer(self, singleShot=True, interval=AUTOSAVE_DELAY_MS)
        self.autosave_timer.timeout.connect(lambda: self.autosave_now(background=True))
        p.changed.connect(self.autosave_timer.start)
        p.frame_changed.connect(lambda _: p.dirty and self.autosave_timer.start())
        p.modified_changed.connect(self.setWindowModified)
        self._restore_layout()
        self._refresh_recent()

    # ---- layout ------------------------------------------------------------------------
    def _dock(self, title: str, widget: QWidget, area, scroll: bool = False) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(f"dock_{title.lower().replace(' ', '_')}")
        if scroll:
            area_widget = QScrollArea()
            area_widget.setWidgetResizable(True)
            area_widget.setWidget(widget)
            widget = area_widget
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        return dock

    def _docks(self) -> None:
        right = Qt.DockWidgetArea.RightDockWidgetArea
        controls = QWidget()
        box = QVBoxLayout(controls)
        for w in (self.mode_panel, self.retiming, self.keyframe_panel, self.solver_panel,
                  self.view_panel, self.edit_panel):  # fmt: skip
            box.addWidget(w)
        box.addStretch(1)
        self.controls_dock = self._dock("Controls", controls, right, scroll=True)
        controls.setMinimumWidth(360)
        self.surfaces_dock = self._dock("Surfaces", self.surfaces,
                                        Qt.DockWidgetArea.LeftDockWidgetArea)  # fmt: skip
        bottom = QWidget()
        col = QVBoxLayout(bottom)
        col.setContentsMargins(2, 2, 2, 2)
        col.addWidget(self.timeline)
        self.curves.setMinimumHeight(120)
        self.curves.setMaximumHeight(240)
        col.addWidget(self.curves, 1)
        self.curves.span_changed.connect(self.timeline.set_margins)  # one time axis
        bottom.setMaximumHeight(340)
        self.timeline_dock = self._dock("Timeline", bottom, Qt.DockWidgetArea.BottomDockWidgetArea)

    def _status_bar(self) -> None:
        self.setStatusBar(StatusBar())
        bar = self.statusBar()
        self.status_message = bar.message_label  # messages: a label of their own
        self.frame_label = QLabel("no clip")
        self.fps_label = QLabel("")
        self.progress = QProgressBar()
        self.progress.setMaximumWidth(220)
        self.progress.setFormat("landmarks %p%")
        self.progress.hide()
        bar.insertWidget(0, self.frame_label)  # left of the messages
        bar.addPermanentWidget(self.fps_label)
        bar.addPermanentWidget(self.progress)

    def _wire(self) -> None:
        s, p, v = self.session, self.project, self.viewer
        s.frame_shown.connect(self._show_frame)
        s.preview_shown.connect(self._show_preview)
        s.message.connect(self.notify)
        s.status.connect(lambda text: self.statusBar().showMessage(text, 4000))
        s.thumbnail_ready.connect(self.timeline.add_thumbnail)
        s.analysis_progress.connect(self._analysis_progress)
        s.analysis_done.connect(self.progress.hide)
        s.retracker.progress.connect(self._retrack_progress)
        s.retracker.finished.connect(lambda *_: self.progress.hide())
        s.warp_started.connect(self.curves.clear_warp)
        s.warp_value.connect(self._warp_value)
        s.warp_done.connect(self._warp_done)
        p.frame_changed.connect(self._frame_label)
        p.frame_changed.connect(lambda _: self._overlays())
        p.edits_changed.connect(lambda _: self._overlays())
        p.landmarks_changed.connect(lambda *_: self._overlays())
        p.clip_changed.connect(self._on_clip)
        p.mode_changed.connect(lambda _: self.retiming.set_report(None))
        self.view_panel.view_changed.connect(v.set_view)
        self.view_panel.overlay_toggled.connect(v.set_overlay_visible)
        self.view_panel.compare_toggled.connect(s.set_compare_mba)
        self.edit_panel.copy_requested.connect(self._copy)
        self.edit_panel.revert_requested.connect(self.revert_frame)
        self.edit_panel.forehead_mode_toggled.connect(self._set_forehead_mode)
        self.edit_panel.edit_mode_toggled.connect(
            lambda on: v.set_editable(on, self.viewer.forehead_mode)
        )
        v.set_editable(True, False)
        v.files_dropped.connect(lambda paths: self.handle_drop(paths[0]))
        v.faces.picked.connect(self.pick_face)
        v.notice_clicked.connect(self._notice_clicked)
        s.input_missing.connect(self._input_missing)
        self.mode_panel.template_chosen.connect(self.use_template)
        self.mode_panel.source_chosen.connect(s.use_source)
        v.landmark_dragged.connect(self._landmark_dragged)
        v.forehead_dragged.connect(self._forehead_dragged)
        v.forehead_clicked.connect(self._forehead_clicked)

    # ---- messages ----------------------------------------------------------------------
    def notify(self, title: str, text: str) -> None:
        self.messages.append((title, text))
        if self.quiet:
            self.statusBar().showMessage(f"{title}: {text}", 8000)
        else:
            QMessageBox.warning(self, title, text)

    # ---- a mode that lacks its input ----------------------------------------------------
    NOTICES = {
        "makeup": "Makeup needs a template photo.\nDrop a face photo here or click to choose "
                  "(or tick skin-only smoothing).",
        "replacement": "Replacement needs a source clip.\nDrop a video of the new face here "
                       "or click to choose.",
    }  # fmt: skip

    def _input_missing(self, text: str) -> None:
        """Unedited frame, no stale figures, and an overlay saying what to give."""
        mode = self.project.mode
        self.viewer.set_notice(self.NOTICES.get(mode, text) if text else "")
        if text:
            self.surfaces.set_field(None)
            self.solver_panel.status.setText(f"no edit: {text}")
            self._overlays()

    def pick_face(self, track_id: int) -> None:
        """Edit face ``track_id`` (clicked in the viewer): the landmarks are analysed again
        for it; the choice is saved with the project and used by the export."""
        self.project.set_face_track(int(track_id))
        self.session.start_analysis()
        self.statusBar().showMessage(f"following face {track_id}: analysing its landmarks", 6000)

    def _notice_clicked(self) -> None:
        if self.project.mode == "makeup":
            self.mode_panel.choose_template()
        elif self.project.mode == "replacement":
            self.mode_panel.choose_source()

    # ---- showing frames ----------------------------------------------------------------
    def _show_frame(self, t: int, original, edited) -> None:
        self.viewer.set_frames(original, edited)
        self.playback.frame_shown(edited is not None)

    def _show_preview(self, request, result) -> None:
        original = self.session.original
        if original is None or self.session.original_t != result.t:
            # The frame worker has not delivered this frame yet (it runs on its own).
            original = result.edited
        left = result.mba if result.mba is not None else original
        self.viewer.set_frames(left, result.edited)
        self._overlays()
        self.surfaces.set_field(result.field, result.stats.get("roi"))
        self.retiming.set_report(result.report)
        st = result.stats
        if result.P is None:
            text = f"frame {result.t}: no face, shown unchanged"
        else:
            warm = f"warm-up {result.warmup} frames (MBA at t-{result.warmup})"
            if getattr(result, "per_frame", False):
                warm = "smoothed track, per-frame warp (the export's frame)"
            if result.fast_guard:
                warm = "fast stage (fold guard from this frame alone; the export's frame follows)"
            if result.provisional:
                warm = PROVISIONAL
            elif result.reused_state:
                warm = f"continued from frame {result.t - 1} ({result.warmup} warm-up frames)"
            text = (
                f"{st.get('method', '')}: {warm}; CG {st.get('cg_iterations', 0)} it, "
                f"residual {st.get('residual_rms', float('nan')):.2f} px, "
                f"{result.compute_ms:.0f} ms"
            )
        self.solver_panel.status.setText(text)
        if result.provisional and not self.statusBar().currentMessage():
            self.statusBar().showMessage(f"preview {PROVISIONAL}", 4000)

    def _overlays(self) -> None:
        p, v = self.project, self.viewer
        if p.info is None:
            return
        t = p.current_frame
        lm = p.landmarks(t)
        r = self.session.result
        fresh = r is not None and r.t == t and r.P is not None
        # Forehead points: the hand placement on this frame, else the propagated ones the
        # preview used (rows 68.. of its control points).
        fh = p.forehead_edits.get(t)
        if fh is None and fresh and len(r.Q) > 68:
            fh = r.Q[68:]
        v.faces.set_faces(p.faces[t], _chosen_track(p.faces[t], p.detected[t]), p.confidence[t])
        v.overlays["landmarks"].set_points(lm)
        v.overlays["forehead"].set_points(fh)
        v.overlays["region"].set_points(lm, fh)
        v.overlays["targets"].set_points(r.Q if fresh else None, r.P if fresh else None)
        grid = self._grid()
        v.overlays["lattice"].set_grid(grid.shape, grid.spacing, r.field if fresh else None)

    def _grid(self):
        from tssw import LatticeGrid

        info = self.project.info
        key = (info.height, info.width)
        if getattr(self, "_grid_key", None) != key:
            self._grid_key, self._grid_obj = key, LatticeGrid(info.height, info.width, 6)
        return self._grid_obj

    def _frame_label(self, t: int) -> None:
        info = self.project.info
        if info is not None:
            self.frame_label.setText(
                f"{timecode(t, info.fps)}  ·  frame {t + 1} of {info.frame_count}  ·  "
                f"{info.width}x{info.height} @ {float(info.fps):.3g} fps"
            )

    def _on_clip(self) -> None:
        info = self.project.info
        self.setWindowTitle(f"{os.path.basename(info.path)}[*] — TSSW Studio")
        self.setWindowModified(self.project.dirty)
        self._frame_label(0)
        self.surfaces.set_field(None)

    def _retrack_progress(self, done: int, total: int) -> None:
        self.progress.setFormat("re-tracking %p%")
        self.progress.show()
        self.progress.setRange(0, total)
        self.progress.setValue(done)

    def _analysis_progress(self, done: int, total: int) -> None:
        self.progress.setFormat("landmarks %p%")
        self.progress.show()
        self.progress.setRange(0, total)
        self.progress.setValue(done)

    def _warp_value(self, item) -> None:
        _, t, cg, residual, jitter = item
        self.curves.set_warp_values(t, cg, residual, jitter)
        if t % 10 == 0:
            self.curves.redraw_warp()

    def _warp_done(self) -> None:
        self.curves.redraw_warp()
        self.timeline.set_jitter_frames(self.curves.high_jitter_frames())

    # ---- landmark editing --------------------------------------------------------------
    def _landmark_dragged(self, i: int, start, end) -> None:
        command = undo.move_landmark(self.session.undo, self.project,
                                     self.project.current_frame, start, end)  # fmt: skip
        # Later frames follow the correction through the tracker, on a worker.
        self.session.retracker.start(command)

    def _forehead_dragged(self, i: int, start, end) -> None:
        undo.place_forehead(self.session.undo, self.project, self.project.current_frame, end)

    def _forehead_clicked(self, x: float, y: float) -> None:
        p = self.project
        t = p.current_frame
        current = p.forehead_edits.get(t)
        placed = [] if current is None else [q for q in current if np.isfinite(q).all()]
        if len(placed) >= 7:
            placed = []  # a click after a full set starts a new placement
        placed.append((x, y))
        pts = np.full((7, 2), np.nan)
        pts[: len(placed)] = placed
        undo.place_forehead(self.session.undo, p, t, pts)

    def _set_forehead_mode(self, on: bool) -> None:
        self.viewer.forehead_mode = on
        self.viewer.set_editable(not on and self.edit_panel.edit.isChecked(), on)
        self.viewer.set_overlay_visible("forehead", True)

    def _copy(self, direction: int) -> None:
        t = self.project.current_frame
        if not undo.copy_landmarks(self.session.undo, self.project, t, t + direction):
            self.statusBar().showMessage("that frame has no landmarks to copy", 3000)

    def copy_prev(self) -> None:
        self._copy(-1)

    def copy_next(self) -> None:
        self._copy(1)

    def revert_frame(self) -> None:
        undo.revert_frame(self.session.undo, self.project, self.project.current_frame)

    def toggle_forehead(self) -> None:
        self.edit_panel.forehead.toggle()

    def undo(self) -> None:
        self.session.undo.undo()

    def redo(self) -> None:
        self.session.undo.redo()

    # ---- lifetime ----------------------------------------------------------------------
    def _restore_layout(self) -> None:
        self._default_state = self.saveState()
        self._panels_menu()
        s = files.settings()
        geometry, state = s.value("geometry"), s.value("window_state")
        if isinstance(geometry, QByteArray):
            self.restoreGeometry(geometry)
        self._fit_to_screen(default=not isinstance(geometry, QByteArray))
        if isinstance(state, QByteArray):
            self.restoreState(state)

    def _panels_menu(self) -> None:
        """View > Panels (show/hide each dock) and View > Reset layout."""
        view = next(a.menu() for a in self.menuBar().actions() if a.text() == "&View")
        view.addSeparator()
        panels = view.addMenu("&Panels")
        for dock in self.findChildren(QDockWidget):
            panels.addAction(dock.toggleViewAction())
        reset = view.addAction("&Reset layout")
        reset.triggered.connect(self.reset_layout)
        self.actions["reset_layout"] = reset

    def autosave_now(self, background: bool = False) -> None:
        """Write this window's recovery file now (when there are unsaved changes); the
        timer's writes go to disk on a thread (the GUI thread only snapshots)."""
        self.autosave_timer.stop()
        try:
            self.autosaver.write(self.project, background)
        except (TsswError, OSError) as exc:
            self.statusBar().showMessage(f"autosave failed: {exc}", 8000)

    def closeEvent(self, event) -> None:  # noqa: N802
        self.playback.pause()
        if not self.maybe_save("quitting"):
            event.ignore()
            return
        self.stop_everything()
        self.autosaver.close()  # a clean exit: nothing to recover
        super().closeEvent(event)

    def stop_everything(self) -> None:
        """Save the layout and stop every worker, the export and the render queue (on quit)."""
        # Closing: what the work says as it stops (an export's "cancelled") goes to the
        # status bar, never a modal box, which would hold the exit until someone answers.
        self.quiet = True
        s = files.settings()
        s.setValue("geometry", self.saveGeometry())
        s.setValue("window_state", self.saveState())
        from app.workers.export import running_export
        from app.workers.threads import wait_for

        export = running_export(self)
        if export is not None:  # its child stops at the next frame and removes its file
            export.cancel.set()
            wait_for(export.worker, 15_000)
        self.session.close()
        self.mode_panel.wait_thumbnails()
        self.render_queue.shutdown()
