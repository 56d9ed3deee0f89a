"""The clip's sound during playback (QtMultimedia), optional by design.

Video frames follow the wall clock (:mod:`app.workers.playback`); the sound is started at
the same clip time and re-seeked at every jump (play, loop wrap, seek while playing), so
the two never drift further apart than one loop. There is no sound, and playback goes on
silently, when the clip has no audio stream, when the machine has no audio output (CI,
Xvfb, a server) or when QtMultimedia's backend cannot load (missing system libraries);
``reason`` then says which.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, QUrl


class ClipAudio(QObject):
    """Plays the audio of the open clip at a given clip time.

    Parameters
    ----------
    force : create the player even without an audio output (the player then runs on its
        own clock; used by tests to check the seeks).
    """

    def __init__(self, parent: QObject | None = None, force: bool = False) -> None:
        super().__init__(parent)
        self.player = None
        self._output = None
        self.reason = "no clip"
        self.force = force

    @property
    def available(self) -> bool:
        return self.player is not None

    def set_clip(self, path: str | None, has_audio: bool = True) -> None:
        """Load the sound of ``path`` (None: no clip)."""
        self.stop()
        self.player = None
        if path is None:
            self.reason = "no clip"
            return
        if not has_audio:
            self.reason = "the clip has no sound"
            return
        try:
            from PySide6.QtMultimedia import QAudioOutput, QMediaDevices, QMediaPlayer
        except ImportError as exc:  # the FFmpeg backend's system libraries are missing
            self.reason = f"no sound: QtMultimedia cannot load ({exc})"
            return
        if not QMediaDevices.audioOutputs() and not self.force:
            self.reason = "no sound: this machine has no audio output"
            return
        self._output = QAudioOutput(self)
        self.player = QMediaPlayer(self)
        self.player.setAudioOutput(self._output)
        # The source loads asynchronously; a seek before it is loaded is lost, so the
        # wanted position is applied again once it is.
        self._wanted: int | None = None
        self.player.mediaStatusChanged.connect(self._loaded)
        self.player.setSource(QUrl.fromLocalFile(str(path)))
        self.reason = ""

    def _loaded(self, status) -> None:
        from PySide6.QtMultimedia import QMediaPlayer

        if status == QMediaPlayer.MediaStatus.LoadedMedia and self._wanted is not None:
            self.player.setPosition(self._wanted)

    def play_from(self, seconds: float) -> None:
        if self.player is not None:
            self.seek(seconds)
            self.player.play()

    def seek(self, seconds: float) -> None:
        if self.player is not None:
            self._wanted = int(round(1000 * max(seconds, 0.0)))
            self.player.setPosition(self._wanted)

    def pause(self) -> None:
        if self.player is not None:
            self.player.pause()

    def stop(self) -> None:
        if self.player is not None:
            self.player.stop()

    def position(self) -> float:
        """Seconds the player is at (NaN without a player)."""
        return float("nan") if self.player is None else self.player.position() / 1000.0
