"""The main window's playback wiring: render cache, loop, sound and what the status bar
says about them (a mixin of :class:`app.window.MainWindow`, like ``FileActions``).

While playing, the status bar shows the achieved rate, the share of frames shown edited
and, when playback drops to unedited frames, that the render cache is still filling; the
timeline's cache bar shows which frames are rendered. A long-GOP clip's scrub proxy is
announced in its own status-bar label.
"""

from __future__ import annotations

from PySide6.QtWidgets import QLabel


class PlaybackWiring:
    """Mixed into the main window; needs ``session``, ``project``, ``playback``,
    ``timeline``, ``fps_label`` and ``actions``."""

    def _wire_playback(self) -> None:
        s, pb = self.session, self.playback
        self.proxy_label = QLabel("")
        self.proxy_label.setContentsMargins(14, 0, 0, 0)  # apart from the playback text
        self.statusBar().addPermanentWidget(self.proxy_label)
        self.proxy_label.hide()
        s.proxy_status.connect(self._proxy_status)
        s.proxy_progress.connect(self._proxy_progress)
        pb.state_changed.connect(self._playing)
        pb.fps_changed.connect(self._playback_label)
        self.project.clip_changed.connect(self._clip_audio)
        self.timeline.set_cache_source(s.render.cached_mask)
        s.render.rendered.connect(lambda _t: self.timeline.update())
        self.project.params_changed.connect(self.timeline.update)
        self.project.edits_changed.connect(lambda _t: self.timeline.update())
        loop = self.actions.get("loop")
        if loop is not None:
            loop.setCheckable(True)
            loop.setChecked(pb.loop)
            loop.toggled.connect(lambda on: setattr(pb, "loop", bool(on)))

    def toggle_loop(self) -> None:
        """The Play menu's "Loop in/out" (the checkable action keeps the state)."""

    def _clip_audio(self) -> None:
        info = self.project.info
        self.playback.pause()
        self.playback.audio.set_clip(info.path, info.has_audio)

    def _playing(self, on: bool) -> None:
        self.session.set_playing(on)
        if not on:
            fraction = self.playback.edited_fraction
            done = "" if fraction != fraction else f" (last play: {100 * fraction:.0f}% edited)"
            self.fps_label.setText("paused" + done)
        elif self.playback.audio.reason and self.project.info is not None:
            self.statusBar().showMessage(f"playing without sound: {self.playback.audio.reason}",
                                         5000)  # fmt: skip

    def _playback_label(self, got: float, want: float) -> None:
        pb = self.playback
        fraction = pb.edited_fraction
        text = f"playing {got:.1f} / {want:.1f} fps · {100 * fraction:.0f}% edited"
        if fraction < 1.0:
            text += " (unedited frames: the render cache is still filling)"
        self.fps_label.setText(text)

    def _proxy_status(self, text: str) -> None:
        self.proxy_label.setText(text)
        self.proxy_label.setVisible(bool(text))

    def _proxy_progress(self, done: int, total: int) -> None:
        if done % 10 == 0 or done == total:
            base = self.proxy_label.text().split(" (")[0]
            self.proxy_label.setText(f"{base} ({100 * done // max(total, 1)}%)")
