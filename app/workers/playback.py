"""Play/pause at the clip's real frame rate, J/K/L shuttle, loop in/out, sound, and what
reached the screen (achieved fps, share of edited frames).

The frame to show is computed from wall-clock time since play started, so when the preview
cannot keep up frames are dropped and the clip still plays in real time. The fps figure
counts frames actually shown (the window calls :meth:`frame_shown`) over the last second;
``edited_fraction`` is the share of them shown edited (from the render cache) since play
started, so the user knows when playback fell back to unedited frames. With ``loop`` on,
playing forwards wraps from the out point to the in point; the sound (``audio``, a
:class:`app.workers.audio.ClipAudio`) plays at normal speed only and follows every jump.
"""

from __future__ import annotations

import time
from collections import deque

from PySide6.QtCore import QObject, QTimer, Signal

from app.project.model import Project
from app.workers.audio import ClipAudio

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
        self.loop = True
        self.audio = ClipAudio(self)
        self._timer = QTimer(self)
        self._timer.setTimerType(self._timer.timerType().PreciseTimer)
        self._timer.timeout.connect(self._tick)
        self._t0 = 0.0
        self._frame0 = 0
        self._shown: deque[float] = deque()
        self.achieved_fps = 0.0
        self.shown = 0  # frames shown since play started
        self.shown_edited = 0  # of which edited

    @property
    def playing(self) -> bool:
        return self.speed != 0

    @property
    def edited_fraction(self) -> float:
        return self.shown_edited / self.shown if self.shown else float("nan")

    def _fps(self) -> float:
        info = self.project.info
        return float(info.fps) if info is not None else 25.0

    def _looping(self) -> bool:
        p = self.project
        return self.loop and (p.in_point, p.out_point) != (0, p.frame_count - 1)

    def play(self, speed: int = 1) -> None:
        if self.project.frame_count == 0:
            return
        p = self.project
        end = p.out_point if self._looping() else p.frame_count - 1
        start = p.in_point if self._looping() else 0
        if speed > 0 and not start <= p.current_frame < end:
            p.set_frame(start)  # play from the start when at (or past) the end, as editors do
        self.speed = speed
        self._restart(p.current_frame)
        self._shown.clear()
        self.shown = self.shown_edited = 0
        # Tick at twice the frame rate so a frame is never more than half a period late.
        self._timer.start(max(1, int(500 / (self._fps() * abs(speed)))))
        self.state_changed.emit(True)

    def _restart(self, frame: int) -> None:
        self._t0 = time.perf_counter()
        self._frame0 = frame
        if self.speed == 1:
            self.audio.play_from(frame / self._fps())
        else:
            self.audio.pause()

    def pause(self) -> None:
        if self.speed == 0:
            return
        self.speed = 0
        self._timer.stop()
        self.audio.pause()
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
        if self.speed > 0 and self._looping() and t > p.out_point:
            self._restart(p.in_point)  # wrap: the in point is shown now, sound jumps too
            p.set_frame(p.in_point)
            return
        if t >= p.frame_count or t < 0:
            p.set_frame(min(max(t, 0), p.frame_count - 1))
            self.pause()
            return
        p.set_frame(t)  # skips every frame the clock has passed: frames are dropped

    def frame_shown(self, edited: bool = False) -> None:
        """Called by the window each time a new frame reached the screen; ``edited`` when
        it was shown edited."""
        if not self.playing:
            return
        now = time.perf_counter()
        self.shown += 1
        self.shown_edited += bool(edited)
        self._shown.append(now)
        while self._shown and now - self._shown[0] > 1.0:
            self._shown.popleft()
        span = now - self._shown[0] if len(self._shown) > 1 else 0.0
        self.achieved_fps = (len(self._shown) - 1) / span if span > 0 else 0.0
        self.fps_changed.emit(self.achieved_fps, self._fps() * abs(self.speed))
