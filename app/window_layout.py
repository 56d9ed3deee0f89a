"""The window's layout on the screen (a mixin of :class:`app.window.MainWindow`): the
default size fitted to the available screen (its real window-manager frame included once
shown), dock sizes that leave the viewer the rest, the render queue kept out of the way
until a job exists, and View > Reset layout.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QApplication, QDockWidget

DEFAULT_SIZE = (1500, 950)


class LayoutActions:
    """Needs the window's docks (``controls_dock``, ``surfaces_dock``, ``timeline_dock``,
    ``queue_dock``), ``render_queue`` and ``_default_state``."""

    def _place_queue_dock(self) -> None:
        """The render queue shares the left area with the Surfaces (a tab) and stays hidden
        until a job is queued: it must not take the viewer's space."""
        self.tabifyDockWidget(self.surfaces_dock, self.queue_dock)
        self.queue_dock.hide()
        self.render_queue.added.connect(lambda _row: self.queue_dock.raise_())

    def _size_docks(self) -> None:
        """Dock sizes for the window's size: the side panels and the timeline take what
        they need and the viewer gets the rest (at 1280x720 too)."""
        w, h = self.width(), self.height()
        side = int(min(380, max(260, 0.22 * w)))
        self.resizeDocks([self.controls_dock, self.surfaces_dock], [420, side],
                         Qt.Orientation.Horizontal)  # fmt: skip
        self.resizeDocks([self.timeline_dock], [int(min(300, max(190, 0.3 * h)))],
                         Qt.Orientation.Vertical)  # fmt: skip

    def _fit_to_screen(self, default: bool) -> None:
        """The default 1500x950, or less on a smaller screen: never beyond the available
        geometry (at 1280x720 the controls and the timeline were off-screen)."""
        screen = self.screen() or QApplication.primaryScreen()
        avail = screen.availableGeometry() if screen is not None else None
        if avail is None or avail.width() <= 0:
            if default:
                self.resize(*DEFAULT_SIZE)
            return
        # The window manager's frame around the window: known once it is shown, else a
        # typical title bar and border.
        frame, inner = self.frameGeometry(), self.geometry()
        deco_w, deco_h = frame.width() - inner.width(), frame.height() - inner.height()
        if not self.isVisible() or deco_h <= 0:
            deco_w, deco_h = 10, 36
        w, h = DEFAULT_SIZE if default else (self.width(), self.height())
        w, h = min(w, avail.width() - deco_w - 10), min(h, avail.height() - deco_h - 4)
        self.resize(w, h)
        if default or not avail.contains(self.frameGeometry()):
            self.move(avail.x() + (avail.width() - w - deco_w) // 2,
                      avail.y() + (avail.height() - h - deco_h) // 2)  # fmt: skip
        if default:
            self._default_fit = self.size()
            self._size_docks()

    def showEvent(self, event) -> None:  # noqa: N802 (Qt API)
        super().showEvent(event)
        if not getattr(self, "_refit_done", False):
            # The real frame is known once the window manager has framed the window.
            self._refit_done = True
            timer = QTimer(self, singleShot=True, interval=400)  # dies with the window
            timer.timeout.connect(self._refit)
            timer.start()

    def _refit(self) -> None:
        """Once framed: keep the default-sized window inside the screen with its real frame
        (a size the user or a restored session chose is left alone)."""
        if self.size() == getattr(self, "_default_fit", None):
            self._fit_to_screen(default=False)

    def reset_layout(self) -> None:
        self.restoreState(self._default_state)
        for dock in self.findChildren(QDockWidget):
            dock.setVisible(dock is not self.queue_dock or bool(self.render_queue.entries))
        self.surfaces_dock.raise_()
        self._fit_to_screen(default=True)
