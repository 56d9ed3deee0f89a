"""The editor's render queue and presets: real window, real batch code, real renders."""

import json
import os

import pytest

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: F401
    SAMPLE,
    isolated_settings,
    no_dangling_threads,
    open_sample,
    window,
)
from tssw import presets
from tssw.video import open_video

pytestmark = pytest.mark.gui


def _frames(path):
    with open_video(path) as r:
        return r.info.frame_count


def test_queue_renders_cancels_and_saves_presets(qtbot, window, tmp_path):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.project.set_mode("expression")
    win.project.set_mode_param("c", 1.7)
    # the preset the editor saves is the look it shows, and loads back whole
    assert win.save_preset_dialog(str(tmp_path / "look.json"))
    look = presets.load(tmp_path / "look.json")
    assert look.mode == "expression" and look.params["c"] == 1.7
    assert look.method == win.project.method and look.name == "look"
    # the open clip between its in and out points, with the editor's landmarks
    win.project.in_point, win.project.out_point = 5, 14
    out = tmp_path / "out"
    (row,) = win.add_to_queue(str(out))
    # a second clip queued behind it, cancelled before it starts
    (other,) = win.batch_dialog([str(SAMPLE)], str(tmp_path / "out2"))
    win.queue_view.tree.setCurrentItem(win.queue_view.tree.topLevelItem(other))
    assert win.queue_view.cancel_button.isEnabled()
    win.queue_view.cancel_selected()
    q = win.render_queue
    qtbot.waitUntil(lambda: not q.busy(), timeout=120_000)
    e = q.entries[row]
    assert e.status == "done", e.result
    assert e.result["frames"] == 10 and _frames(e.job.output) == 10
    assert e.job.output == str(out / "grid_bbaf2n_expression.mp4")
    assert e.cleanup and not os.path.exists(e.cleanup)  # the landmarks file is removed
    assert q.entries[other].status == "cancelled"
    assert not os.path.exists(tmp_path / "out2" / "grid_bbaf2n_expression.mp4")
    # the dock learns the end through the queue's last status signal: wait for it to arrive
    qtbot.waitUntil(lambda: "done" in win.queue_view.tree.topLevelItem(row).text(2),
                    timeout=10_000)  # fmt: skip
    win.queue_view.tree.setCurrentItem(win.queue_view.tree.topLevelItem(row))
    assert win.queue_view.open_button.isEnabled() and not win.queue_view.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: win.queue_view.bars[row].value() == 100, timeout=10_000)
    # queued again: the output exists, so it is skipped like `tssw batch` does
    (again,) = win.add_to_queue(str(out))
    qtbot.waitUntil(lambda: not q.busy(), timeout=60_000)
    assert q.entries[again].status == "skipped"
    assert json.loads((tmp_path / "look.json").read_text())["format"] == "tssw-preset"
