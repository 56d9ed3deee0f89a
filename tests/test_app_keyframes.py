"""Editor keyframes: c keyed at two frames through the Keyframes panel fades the edit in
(unedited before the first key, the full edit after the last) in the render cache and the
export; keys show on the timeline, save with the project and are removable."""

from __future__ import annotations

import cv2
import numpy as np

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)


def _changed(a, b) -> int:
    ga, gb = (cv2.cvtColor(x, cv2.COLOR_BGR2GRAY).astype(int) for x in (a, b))
    return int(np.count_nonzero(np.abs(ga - gb) > 12))


def test_keyed_c_fades_the_edit_in(qtbot, window, tmp_path):  # noqa: F811
    from app.workers.export import start_export
    from tssw.video import open_video

    win = window
    open_sample(qtbot, win)
    p, panel = win.project, win.keyframe_panel
    slider = win.mode_panel.controls["expression"]["c"]
    p.set_frame(20)
    slider.setValue(1.0)
    panel.ramp.setCurrentText("ease")
    panel.set_key.click()
    p.set_frame(40)
    slider.setValue(2.2)
    panel.ramp.setCurrentText("linear")
    panel.set_key.click()
    assert p.keys("expression", "c") == [(20, 1.0, "ease"), (40, 2.2, "linear")]
    assert win.timeline.key_frames() == [20, 40]
    assert panel.set_key.text() == "Update key" and panel.remove_key.isEnabled()
    assert "20: 1.00 ease" in panel.keys_label.text()
    spec = win.session.spec()
    assert dict(spec.mode_params)["c"] == 2.2  # the mode is built at the farthest key
    # The render cache follows the keys: before the ramp unedited, after it the full edit.
    p.set_in_point(10)
    p.set_out_point(50)
    qtbot.waitUntil(lambda: win.timeline.cached_frames()[[12, 30, 45]].all(), timeout=60_000)
    render = win.session.render
    out = tmp_path / "fade.mp4"
    job = start_export(win, str(out), (0, p.frame_count), crf=0)
    qtbot.waitUntil(lambda: job.ended, timeout=120_000)
    assert job.result is not None, win.messages
    with open_video(out) as exported, open_video(p.info.path) as source:
        before, ramp, after = (_changed(render.frame(t), source.frame(t)) for t in (12, 30, 45))
        assert before < 10 and after > 60 and 5 < ramp < after, (before, ramp, after)
        for t in (12, 30, 45):  # the export wrote the same frames
            assert _changed(render.frame(t), exported.frame(t)) < 10, t
    # Saved with the project, and removable.
    from app.project import io

    data = io.to_dict(p)
    assert data["keyframes"] == [
        {"mode": "expression", "param": "c", "keys": [[20, 1.0, "ease"], [40, 2.2, "linear"]]}
    ]
    path = tmp_path / "keys.tssw.json"
    io.save(p, str(path))
    back = io.read(str(path))
    assert [list(k) for k in back["keyframes"][0]["keys"]] == [
        [20, 1.0, "ease"],
        [40, 2.2, "linear"],
    ]
    import json

    import pytest

    bad = json.loads(path.read_text())
    bad["keyframes"][0]["keys"].append([10_000, 1.5, "linear"])
    path.write_text(json.dumps(bad))
    with pytest.raises(io.ProjectFileError, match="keyframes have frame 10000"):
        io.read(str(path))
    panel.remove_key.click()
    assert p.keys("expression", "c") == [(20, 1.0, "ease")]
    assert win.timeline.key_frames() == [20]


def test_keys_on_both_sides_of_neutral_are_refused(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    p, panel = win.project, win.keyframe_panel
    slider = win.mode_panel.controls["expression"]["c"]
    p.set_frame(5)
    slider.setValue(0.6)
    panel.set_key.click()
    p.set_frame(30)
    slider.setValue(1.5)
    panel.set_key.click()
    assert p.keys("expression", "c") == [(5, 0.6, "linear")]
    assert "one side" in panel.keys_label.text()
