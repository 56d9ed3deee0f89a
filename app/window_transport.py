"""The window's transport and view slots (Shotcut/Resolve keys): step, shuttle, marks, zoom.

A mixin of :class:`app.window.MainWindow`; it uses the window's ``project``, ``playback``,
``timeline`` and ``viewer``.
"""

from __future__ import annotations


class TransportActions:
    """Slots bound by ``app.actions`` to the Play and View menus."""

    def _step(self, n: int) -> None:
        self.playback.pause()
        self.project.set_frame(self.project.current_frame + n)

    def _second(self) -> int:
        info = self.project.info
        return max(1, round(float(info.fps))) if info else 25

    def toggle_play(self) -> None:
        self.playback.toggle()

    def shuttle_back(self) -> None:
        self.playback.shuttle(-1)

    def shuttle_stop(self) -> None:
        self.playback.shuttle(0)

    def shuttle_forward(self) -> None:
        self.playback.shuttle(1)

    def prev_frame(self) -> None:
        self._step(-1)

    def next_frame(self) -> None:
        self._step(1)

    def back_second(self) -> None:
        self._step(-self._second())

    def forward_second(self) -> None:
        self._step(self._second())

    def first_frame(self) -> None:
        self._step(-self.project.frame_count)

    def last_frame(self) -> None:
        self._step(self.project.frame_count)

    def mark_in(self) -> None:
        self.project.set_in_point(self.project.current_frame)

    def mark_out(self) -> None:
        self.project.set_out_point(self.project.current_frame)

    def _jump_mark(self, direction: int) -> None:
        marks = self.timeline.marks()
        t = self.project.current_frame
        cand = marks[marks > t] if direction > 0 else marks[marks < t][::-1]
        if len(cand):
            self._step(int(cand[0]) - t)

    def prev_mark(self) -> None:
        self._jump_mark(-1)

    def next_mark(self) -> None:
        self._jump_mark(1)

    def fit_view(self) -> None:
        self.viewer.fit()

    def zoom_in(self) -> None:
        self.viewer.zoom(1.25)

    def zoom_out(self) -> None:
        self.viewer.zoom(0.8)
