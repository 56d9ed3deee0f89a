"""Editor layout on a small screen, under a real X server (Xvfb) with a window manager
(openbox, when installed): at 1280x720 the window fits the screen, the Controls dock
scrolls instead of being cut, the render queue takes no space until a job exists, the
viewer keeps a good share of the window, and View > Panels / Reset layout work."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import json, os, subprocess, sys, time
    wm = subprocess.Popen(["openbox"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) \\
        if os.environ.get("WITH_WM") else None
    time.sleep(0.5 if wm else 0)
    from PySide6.QtCore import QSettings, QStandardPaths
    from PySide6.QtWidgets import QApplication, QScrollArea
    app = QApplication([])
    app.setOrganizationName("TSSW-test"); app.setApplicationName("layout test")
    QStandardPaths.setTestModeEnabled(True)
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, sys.argv[1])
    from app.window import MainWindow

    def settle(s):
        end = time.monotonic() + s
        while time.monotonic() < end:
            app.processEvents(); time.sleep(0.01)

    def inside(rect, outer):
        return outer.contains(rect)

    win = MainWindow(quiet=True, allow_gl=False)
    win.show()
    settle(2.0)
    screen = win.screen().availableGeometry()
    scroll = win.controls_dock.widget()
    assert isinstance(scroll, QScrollArea)
    out = {
        "screen": [screen.width(), screen.height()],
        "frame": [win.frameGeometry().x(), win.frameGeometry().y(),
                  win.frameGeometry().width(), win.frameGeometry().height()],
        "fits": inside(win.frameGeometry(), screen),
        "timeline_on_screen": all(
            inside(d.geometry().translated(win.geometry().topLeft()), screen)
            for d in (win.timeline_dock, win.controls_dock)),
        "controls_scroll_max": scroll.verticalScrollBar().maximum(),
        "controls_content_h": scroll.widget().sizeHint().height(),
        "controls_viewport_h": scroll.viewport().height(),
        "queue_visible": win.queue_dock.isVisible(),
        "viewer": [win.viewer.width(), win.viewer.height()],
        "window": [win.width(), win.height()],
    }
    view = next(a.menu() for a in win.menuBar().actions() if a.text() == "&View")
    panels = next(a.menu() for a in view.actions() if a.text() == "&Panels")
    names = [a.text() for a in panels.actions()]
    out["panels"] = names
    toggle = next(a for a in panels.actions() if a.text() == "Controls")
    toggle.trigger(); settle(0.3)
    out["controls_hidden"] = not win.controls_dock.isVisible()
    wide = win.viewer.width()
    out["viewer_wider_without_controls"] = wide > out["viewer"][0]
    win.actions["reset_layout"].trigger(); settle(0.5)
    out["after_reset"] = {
        "controls": win.controls_dock.isVisible(), "queue": win.queue_dock.isVisible(),
        "timeline": win.timeline_dock.isVisible(), "surfaces": win.surfaces_dock.isVisible(),
        "viewer": [win.viewer.width(), win.viewer.height()],
        "fits": inside(win.frameGeometry(), screen),
    }
    print("RESULT " + json.dumps(out))
    win.close(); settle(0.2)
    if wm:
        wm.terminate()
    """
)


@pytest.mark.skipif(
    shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt-get install xvfb)"
)
def test_layout_at_1280x720_under_xvfb(tmp_path):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "QT_QPA_PLATFORM": "xcb", "PYTHONPATH": root, "HOME": str(tmp_path)}
    if shutil.which("openbox"):
        env["WITH_WM"] = "1"
    res = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 1280x720x24", sys.executable, "-c", SCRIPT,
         str(tmp_path)],
        capture_output=True, text=True, timeout=120, env=env, cwd=root,
    )  # fmt: skip
    lines = [x for x in res.stdout.splitlines() if x.startswith("RESULT ")]
    assert res.returncode == 0 and lines, res.stdout + res.stderr
    out = json.loads(lines[0][len("RESULT ") :])
    assert out["screen"][0] <= 1280 and out["fits"], out
    assert out["timeline_on_screen"], out
    # The controls are taller than the dock: it scrolls to all of them.
    assert out["controls_content_h"] > out["controls_viewport_h"], out
    assert out["controls_scroll_max"] > 0, out
    assert not out["queue_visible"], out
    vw, vh = out["viewer"]
    ww, wh = out["window"]
    assert vw >= 0.4 * ww and vh >= 0.5 * wh, out
    assert {"Controls", "Surfaces", "Timeline", "Render queue"} <= set(out["panels"]), out
    assert out["controls_hidden"] and out["viewer_wider_without_controls"], out
    after = out["after_reset"]
    assert after["controls"] and after["timeline"] and after["surfaces"], out
    assert not after["queue"] and after["fits"], out
    assert abs(after["viewer"][0] - vw) <= 40 and abs(after["viewer"][1] - vh) <= 40, out
