"""Play/pause at the clip's real frame rate, J/K/L shuttle, and the achieved fps.

The frame to show is computed from wall-clock time since play started, so when the preview
cannot keep up frames are dropped and the clip still plays in real time. The fps figure
counts frames actually shown (the viewer calls :meth:`frame_shown`) over the last second.
"""

from __future__ import annotations

import time
from collections import deque

from PySide6.QtCore import QObject, QTimer, Signal

from app.project.model import Project

SHUTTLE = (1, 2, 4, 8)


class Playback(QObject):
    """Drives ``project.current_frame`` while playing.

    Signals
    -------
    state_changed(bool) : playing or not.
    fps_changed(float, float) : (achieved display fps, target fps incl. shuttle speed).
    """

    state_changed = Signal(bool)
    fps_changed = Signal(float, float)

    def __init__(self, project: Project, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.project = project
        self.speed = 0  # frames of clip time per frame of real time, signed; 0 = paused
        self._timer = QTimer(self)
        self._timer.setTimerType(self._timer.timerType().PreciseTimer)
        self._timer.timeout.connect(self._tick)
        self._t0 = 0.0
        self._frame0 = 0
        self._shown: deque[float] = deque()
        self.achieved_fps = 0.0

    @property
    def playing(self) -> bool:
        return self.speed != 0

    def _fps(self) -> float:
        info = self.project.info
        return float(info.fps) if info is not None else 25.0

    def play(self, speed: int = 1) -> None:
        if self.project.frame_count == 0:
            return
        p = self.project
        if speed > 0 and p.current_frame >= p.frame_count - 1:
            p.set_frame(0)  # play from the start when at the end, as editors do
        self.speed = speed
        self._t0 = time.perf_counter()
        self._frame0 = p.current_frame
        self._shown.clear()
        # Tick at twice the frame rate so a frame is never more than half a period late.
        self._timer.start(max(1, int(500 / (self._fps() * abs(speed)))))
        self.state_changed.emit(True)

    def pause(self) -> None:
        if self.speed == 0:
            return
        self.speed = 0
        self._timer.stop()
        self.state_changed.emit(False)

    def toggle(self) -> None:
        self.pause() if self.playing else self.play(1)

    def shuttle(self, direction: int) -> None:
        """J (-1) / L (+1): start, or speed up in that direction; K (0) stops."""
        if direction == 0:
            self.pause()
            return
        if self.speed * direction > 0:
            i = min(SHUTTLE.index(abs(self.speed)) + 1, len(SHUTTLE) - 1)
        else:
            i = 0
        self.play(direction * SHUTTLE[i])

    def _tick(self) -> None:
        p = self.project
        elapsed = time.perf_counter() - self._t0
        t = self._frame0 + int(elapsed * self._fps() * self.speed)
        if t >= p.frame_count or t < 0:
            p.set_frame(min(max(t, 0), p.frame_count - 1))
            self.pause()
            return
        p.set_frame(t)  # skips every frame the clock has passed: frames are dropped

    def frame_shown(self) -> None:
        """Called by the window each time a new frame reached the screen."""
        if not self.playing:
            return
        now = time.perf_counter()
        self._shown.append(now)
        while self._shown and now - self._shown[0] > 1.0:
            self._shown.popleft()
        span = now - self._shown[0] if len(self._shown) > 1 else 0.0
        self.achieved_fps = (len(self._shown) - 1) / span if span > 0 else 0.0
        self.fps_changed.emit(self.achieved_fps, self._fps() * abs(self.speed))
