"""The window's face-box flow (a mixin of :class:`app.window.MainWindow`).

On a frame where no face was found, or after Edit > Draw face box (B), a drag on the viewer
draws a box around the face. The box is searched on a worker
(:func:`tssw.landmarks.face_box.fit_in_box`: upsampled, inside the box only); the face found
becomes the frame's hand-corrected landmarks (one undo step, saved with the project, used
by the export) and the tracker follows it through the next frames, as after a landmark
drag (the re-tracked frames join the same undo step).
"""

from __future__ import annotations

import numpy as np

from app.project import undo
from app.workers import face_box
from app.workers.threads import start_generator
from tssw.landmarks.face_box import clean_box


class FaceBoxActions:
    """Needs ``self.project``, ``self.session``, ``self.viewer``, ``self.edit_panel`` and the
    status bar."""

    def _wire_face_box(self) -> None:
        self.box_worker = None
        self._box_forced = False
        self.viewer.box.drawn.connect(self._face_box_drawn)
        p = self.project
        p.frame_changed.connect(self._frame_for_box)
        p.landmarks_changed.connect(lambda *_: self._update_box_mode())
        p.edits_changed.connect(lambda *_: self._update_box_mode())

    def no_face_here(self) -> bool:
        """The current frame was analysed and has no face (nor a hand correction)."""
        p = self.project
        if p.info is None:
            return False
        t = p.current_frame
        return bool(p.analysed[t]) and bool(np.isnan(p.landmarks(t)).all())

    def draw_face_box(self) -> None:
        """Edit > Draw face box: the next drag on the viewer boxes a face (again: off)."""
        self._box_forced = not self._box_forced
        self._update_box_mode()
        if self._box_forced:
            self.statusBar().showMessage("drag a box around the face to follow", 8000)

    def _frame_for_box(self, _t: int) -> None:
        self.viewer.box.clear()
        self._update_box_mode()

    def _update_box_mode(self) -> None:
        missing = self.no_face_here()
        on = self._box_forced or missing
        if on != self.viewer.box.active:
            self.viewer.set_box_mode(on)
        if missing and not self._box_forced:
            self.statusBar().showMessage(
                f"no face found on frame {self.project.current_frame}: drag a box around "
                "the face to find it", 8000,
            )  # fmt: skip

    def _face_box_drawn(self, x0: float, y0: float, x1: float, y1: float) -> None:
        p, s = self.project, self.session
        t = p.current_frame
        frame = s.original if s.original_t == t else None
        if frame is None or self.box_worker is not None:
            self.statusBar().showMessage("the frame is still loading: draw the box again", 4000)
            self.viewer.box.clear()
            return
        try:
            box = clean_box((x0, y0, x1, y1), frame.shape)
        except ValueError as exc:
            self.statusBar().showMessage(str(exc), 6000)
            self.viewer.box.clear()
            return
        self.statusBar().showMessage(f"looking for the face in the box on frame {t}...")
        self.box_worker = start_generator(
            face_box.fit_box, np.array(frame), t, box,
            on_yield=self._face_box_fitted,
            on_error=lambda exc: self.notify("Face box", str(exc).splitlines()[0]),
            on_done=self._face_box_done,
        )  # fmt: skip

    def _face_box_done(self) -> None:
        self.box_worker = None

    def _face_box_fitted(self, item) -> None:
        t, fit = item
        p = self.project
        if p.info is None or t >= p.frame_count:
            return
        before = p.landmark_edits.get(t)
        self.edit_panel.set_box_fit(t, fit.points, fit.confidence)
        command = undo.DragEdit(p, t, "landmarks", before, fit.points, f"Face box (frame {t})")
        self.session.undo.push(command)
        self._box_forced = False
        self.viewer.box.clear()
        self._update_box_mode()
        how = "found in the box" if fit.detected else "fitted to the box (no detection in it)"
        text = f"frame {t}: face {how}, confidence {fit.confidence:.2f}"
        if self.session.retracker.start(command):
            text += "; following it through the next frames"
        self.statusBar().showMessage(text, 8000)
