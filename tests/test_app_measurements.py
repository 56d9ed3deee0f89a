"""Editor: the per-frame measurements under the timeline export as JSON."""

from __future__ import annotations

import json

from tests.app_fixtures import (  # noqa: F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)
from tssw.pipeline import DEFAULT_METHOD


def test_measurements_export_as_json(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.export import write_measurements

    win = window
    open_sample(qtbot, win)
    # the warp curves are filled by a background analysis: wait for a few frames of them
    qtbot.waitUntil(lambda: sum(v == v for v in win.curves.values["cg"]) > 10, timeout=60_000)
    out = tmp_path / "m.json"
    write_measurements(win, out)
    data = json.loads(out.read_text())
    assert data["format"] == "tssw-studio-measurements" and data["frame_count"] == 75
    assert data["beta"] == win.project.beta and data["method"] == DEFAULT_METHOD
    speed = data["curves"]["speed"]
    assert len(speed) == 75 and sum(s is not None for s in speed) > 70
    cg = [c for c in data["curves"]["cg"] if c is not None]
    # the default warps each frame by MBA (no CG); the paper's TSSW runs CG iterations
    assert len(cg) > 10 and min(cg) >= 0
