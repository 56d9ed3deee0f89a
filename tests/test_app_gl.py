"""Editor: the 3D surface view draws the warp surfaces where OpenGL is available (Xvfb)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    from PySide6.QtWidgets import QApplication
    app = QApplication([])
    from app.views.surfaces import SurfacePlots, gl_available
    ok, why = gl_available()
    if not ok:
        print("NO-GL", why); sys.exit(3)
    w = SurfacePlots(allow_gl=True)
    w.resize(600, 400); w.show(); w.tabs.setCurrentIndex(1)
    yy, xx = np.mgrid[0:120, 0:160].astype(np.float32)
    bump = np.exp(-((xx - 80) ** 2 + (yy - 60) ** 2) / 300.0)
    w.set_field(np.stack([2 * bump, -bump]), roi=(0, 0, 160, 120))
    for _ in range(20):
        app.processEvents()
    img = w.gl_view.grabFramebuffer()
    a = np.array([img.pixelColor(x, y).lightness() for x in range(0, img.width(), 7)
                  for y in range(0, img.height(), 7)])
    print("LIGHT", a.min(), a.max(), (a > 40).mean())
    # the grid alone lights about 4% of the samples; the two surfaces about 20%
    sys.exit(0 if a.max() - a.min() > 60 and 0.1 < (a > 40).mean() < 0.9 else 4)
    """
)


@pytest.mark.skipif(
    shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt-get install xvfb)"
)
def test_gl_view_draws_both_surfaces_under_xvfb():
    res = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", sys.executable, "-c", SCRIPT],
        capture_output=True, text=True, timeout=120,
        env={**__import__("os").environ, "QT_QPA_PLATFORM": "xcb"},
    )  # fmt: skip
    if res.returncode == 3:
        pytest.skip(res.stdout.strip())
    assert res.returncode == 0, res.stdout + res.stderr
