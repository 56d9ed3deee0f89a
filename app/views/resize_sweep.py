"""Count a widget's resize events while its window is swept through sizes.

Used by the freeze test and ``app.bench_responsiveness``: a viewer whose fit changes its own
size (scrollbars appearing and disappearing) shows up as thousands of resize events for one
window size instead of one or two.
"""

from __future__ import annotations

import time

from PySide6.QtCore import QEvent, QObject


class ResizeCounter(QObject):
    """Counts resize events of the widget it is installed on (``count`` since ``reset``)."""

    def __init__(self, widget) -> None:
        super().__init__(widget)
        self.count = 0
        widget.installEventFilter(self)

    def reset(self) -> None:
        self.count = 0

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 (Qt API)
        if event.type() == QEvent.Type.Resize:
            self.count += 1
        return False


def settle(app, seconds: float) -> None:
    """Turn the event loop for ``seconds`` (posted resizes and layouts are delivered)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()


def sweep(app, window, watched, sizes, settle_s: float = 0.02) -> list[tuple[int, int, int]]:
    """Resize ``window`` to each ``(w, h)`` in ``sizes`` and count resize events of
    ``watched`` (a widget inside it) until the loop settles.

    Returns
    -------
    list of (w, h, resize events of ``watched`` for that size), one per size.
    """
    counter = ResizeCounter(watched)
    out = []
    for w, h in sizes:
        counter.reset()
        window.resize(w, h)
        settle(app, settle_s)
        out.append((w, h, counter.count))
    watched.removeEventFilter(counter)
    counter.deleteLater()
    return out
