"""A user's session, run in its own process by the crash-recovery test.

    python -m tests._crash_session CLIP

Starts the editor through ``app.main.main`` (as ``tssw-studio CLIP`` does), waits for the
analysis, then edits as a user would through the window's controls: beauty mode, strength
0.35, alpha 2.5 on the solver slider, a landmark dragged on frame 10, in/out points at 5
and 60, and stops on frame 30. Prints ``EDITED`` and keeps running until killed.
"""

from __future__ import annotations

import sys

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QApplication


def edit() -> None:
    from app.project.model import MODES
    from app.window import MainWindow

    wins = [w for w in QApplication.topLevelWidgets() if isinstance(w, MainWindow)]
    p = wins[0].project if wins else None
    if p is None or p.info is None or not p.analysed.all() or wins[0].session.busy:
        QTimer.singleShot(100, edit)
        return
    win = wins[0]
    win.mode_panel.buttons.button(MODES.index("beauty")).click()
    win.mode_panel.controls["beauty"]["strength"].setValue(0.35)
    win.solver_panel.alpha.setValue(2.5)
    p.set_frame(10)
    before = p.landmarks(10).copy()
    after = before.copy()
    after[30] += (4.0, -3.0)  # the nose tip, dragged
    win.viewer.landmark_dragged.emit(30, before, after)
    p.set_frame(5)
    win.mark_in()
    p.set_frame(60)
    win.mark_out()
    p.set_frame(30)
    print("EDITED", flush=True)


if __name__ == "__main__":
    import app.main

    qapp = QApplication(sys.argv[:1])  # main() uses it; the timer needs its event loop
    QTimer.singleShot(200, edit)
    sys.exit(app.main.main(sys.argv[1:]))
