"""The README's editor screenshots, taken from the running editor as a user sees it.

Run under a real X server with a window manager, at the default window size::

    xvfb-run -a -s "-screen 0 1600x1000x24" python -m app.screenshots resources/docs

It starts openbox (when installed and no window manager runs), opens the bundled sample with
fresh settings, waits for the landmark analysis, the preview and the per-frame curves, moves
to frame 37 and grabs the whole screen (``main_window.png``, window frame included, as
``import -window root`` would) and the 3D tab of the Surfaces dock (``surfaces_3d.png``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

FRAME = 37  # the mouth is open: the expression edit shows


def _settle(app, seconds: float, until=None) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        app.processEvents()
        if until is not None and until():
            return True
        time.sleep(0.01)
    return until is None


def _surfaces_3d(win, screen):
    """The 3D tab's title above the middle band of its GL view (the surfaces), as shown on
    screen (a grab of the screen: the GL pixels as drawn)."""
    from PySide6.QtGui import QPainter, QPixmap

    title, view = win.surfaces.gl_title, win.surfaces.gl_view
    band = min(view.height(), int(0.85 * view.width()))
    top = view.mapToGlobal(view.rect().topLeft())
    y = top.y() + (view.height() - band) // 2
    gl = screen.grabWindow(0, top.x(), y, view.width(), band)
    head = title.grab()
    out = QPixmap(max(gl.width(), head.width()), head.height() + gl.height())
    out.fill(title.palette().window().color())
    painter = QPainter(out)
    painter.drawPixmap(0, 0, head)
    painter.drawPixmap(0, head.height(), gl)
    painter.end()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.screenshots")
    parser.add_argument("outdir", help="folder for main_window.png and surfaces_3d.png")
    args = parser.parse_args(argv)
    wm = None
    if shutil.which("openbox") and os.environ.get("DISPLAY"):
        wm = subprocess.Popen(["openbox"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(0.5)
    from PySide6.QtCore import QSettings, QStandardPaths
    from PySide6.QtWidgets import QApplication

    from app.main import SAMPLE
    from app.window import MainWindow

    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setOrganizationName("TSSW-screenshots")
    app.setApplicationName("TSSW Studio")
    QStandardPaths.setTestModeEnabled(True)
    # Fresh settings: the editor's QSettings("TSSW", ...) is NativeFormat, so both formats
    # point at a new folder (test mode alone shares ~/.qttest with the offscreen tests, whose
    # 640x480 windows were restored here as a saved geometry).
    fresh = tempfile.mkdtemp()
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    for fmt in (QSettings.Format.IniFormat, QSettings.Format.NativeFormat):
        QSettings.setPath(fmt, QSettings.Scope.UserScope, fresh)
    win = MainWindow(quiet=True)
    win.show()
    win.open_path(str(SAMPLE))
    s, p = win.session, win.project
    ready = _settle(app, 180, lambda: p.info is not None and p.analysed.all()
                    and s.analysis_worker is None)  # fmt: skip
    if not ready:
        print("the sample's analysis did not finish in 180 s", file=sys.stderr)
        return 1
    p.set_frame(FRAME)
    _settle(app, 120, lambda: s.warp_worker is None and s.result is not None
            and s.result.t == FRAME)  # fmt: skip
    _settle(app, 3.0)
    os.makedirs(args.outdir, exist_ok=True)
    screen = win.screen()
    screen.grabWindow(0).save(os.path.join(args.outdir, "main_window.png"))
    win.surfaces.tabs.setCurrentIndex(1)
    _settle(app, 2.0)
    shot = _surfaces_3d(win, screen)
    shot.save(os.path.join(args.outdir, "surfaces_3d.png"))
    print(f"wrote main_window.png ({screen.size().width()}x{screen.size().height()}) and "
          f"surfaces_3d.png ({shot.width()}x{shot.height()}) to {args.outdir}")  # fmt: skip
    win.close()
    _settle(app, 0.5)
    if wm is not None:
        wm.terminate()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
