"""Editor: every mode previews through the worker; alpha changes the preview."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: E402, F401
    SAMPLE,
    changed_pixels,
    drop_file,
    isolated_settings,
    no_dangling_threads,
    open_sample,
    wait_preview,
    window,
)


@pytest.fixture(autouse=True)
def _landmark_cache(tmp_path, monkeypatch):
    # The replacement source is tracked through the engine's cache: keep it per test.
    monkeypatch.setenv("TSSW_CACHE", str(tmp_path / "cache"))


def test_alpha_changes_the_preview_through_the_worker(qtbot, window):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    # alpha weighs the paper's TSSW (the default warps each frame by MBA): choose it
    win.solver_panel.method.setCurrentText("tssw")
    assert win.project.method == "tssw"
    win.project.set_frame(50)
    before = wait_preview(qtbot, win)
    assert before.P is not None and before.warmup >= 0
    original = win.session.original
    assert changed_pixels(before.edited, original) > 50, "c = 1.3 moves the mouth"
    # Move the alpha slider as a user would (its spin box shows the value).
    win.solver_panel.alpha.setValue(6.0)
    assert win.project.alpha == 6.0
    after = wait_preview(qtbot, win)
    assert after.t == 50 and not np.array_equal(after.edited, before.edited)
    # The final result has the full warm-up (8 frames before t), shown in the panel.
    qtbot.waitUntil(lambda: win.session.result.warmup == 8, timeout=10_000)
    assert "warm-up 8 frames" in win.solver_panel.status.text()
    # The method switch gives per-frame MBA: a different field again.
    win.solver_panel.method.setCurrentText("mba")
    mba = wait_preview(qtbot, win)
    assert mba.stats["method"] == "mba"
    assert not np.allclose(mba.field, after.field)
    # The default: the smoothed track, warped per frame, said so in the panel.
    win.solver_panel.method.setCurrentText("smooth")
    smooth = wait_preview(qtbot, win)
    assert smooth.per_frame and "per-frame warp" in win.solver_panel.status.text()
    assert not np.allclose(smooth.field, mba.field)  # the smoothed track moved the points


def test_every_mode_previews(qtbot, window, tmp_path):  # noqa: F811
    win = window
    open_sample(qtbot, win)
    win.project.set_frame(30)
    results = {}
    for mode in ("expression", "beauty"):
        win.mode_panel.buttons.button(("expression", "beauty").index(mode)).click()
        assert win.project.mode == mode
        results[mode] = wait_preview(qtbot, win, timeout=30_000).edited
    # Makeup: a photo dropped in makeup mode becomes the template (a real face photo,
    # taken from another frame of the clip so the test needs no outside data).
    win.mode_panel.buttons.button(2).click()
    photo = tmp_path / "template.png"
    from tssw.video import open_video

    with open_video(str(SAMPLE)) as reader:
        cv2.imwrite(str(photo), reader.frame(60))
    drop_file(qtbot, win, photo)
    assert win.project.mode_params["makeup"]["template"] == str(photo)
    results["makeup"] = wait_preview(qtbot, win, timeout=30_000).edited
    # Replacement: a video dropped in replacement mode becomes the source clip.
    win.mode_panel.buttons.button(3).click()
    source = tmp_path / "source.mpg"
    shutil.copy(SAMPLE, source)
    drop_file(qtbot, win, source)
    # The source is checked on a worker before it is used.
    qtbot.waitUntil(
        lambda: win.project.mode_params["replacement"]["source"] == str(source), timeout=30_000
    )
    assert win.project.info.path == str(SAMPLE), "the open clip did not change"
    results["replacement"] = wait_preview(qtbot, win, timeout=60_000).edited
    assert not win.messages, win.messages
    original = win.session.original
    for mode, image in results.items():
        assert changed_pixels(image, original) > 30, f"{mode} changed nothing"
    assert changed_pixels(results["expression"], results["beauty"]) > 30


def test_shape_panel_sliders_edit_the_preview_and_reset(qtbot, window):  # noqa: F811
    from tssw.modes.shape import CONTROL_NAMES

    win = window
    open_sample(qtbot, win)
    win.project.set_frame(30)
    from app.project.model import MODES

    win.mode_panel.buttons.button(MODES.index("shape")).click()
    assert win.project.mode == "shape"
    sliders = win.mode_panel.controls["shape"]
    assert set(sliders) == set(CONTROL_NAMES)  # one slider per named control
    neutral = wait_preview(qtbot, win, timeout=30_000).edited
    assert changed_pixels(neutral, win.session.original) == 0, "all controls at 0"
    sliders["eyes"].setValue(0.8)
    sliders["jaw"].setValue(-0.6)
    assert win.project.mode_params["shape"]["eyes"] == 0.8
    edited = wait_preview(qtbot, win, timeout=30_000).edited
    assert changed_pixels(edited, win.session.original) > 100
    # The reset next to a slider puts only that control back to 0.
    from PySide6.QtWidgets import QPushButton

    win.mode_panel.findChild(QPushButton, "shape_eyes_reset").click()
    assert win.project.mode_params["shape"]["eyes"] == 0.0
    assert sliders["eyes"].value() == 0.0
    assert win.project.mode_params["shape"]["jaw"] == -0.6


def test_shape_settings_survive_a_project_file(qapp, tmp_path):
    from app.project import io as project_io
    from app.project.model import Project
    from app.project.schema import ProjectFileError
    from tests.test_app_project_file import _project

    p = _project()
    p.set_mode("shape")
    p.set_mode_param("eyes", 0.4)
    p.set_mode_param("jaw", -0.75)
    path = str(tmp_path / "work.json")
    project_io.save(p, path)
    q = Project()
    q.set_clip(p.info)
    project_io.apply(q, project_io.read(path))
    assert q.mode == "shape"
    assert (q.mode_params["shape"]["eyes"], q.mode_params["shape"]["jaw"]) == (0.4, -0.75)
    # A value outside a control's range is refused with a one-line message.
    from pathlib import Path

    text = Path(path).read_text().replace('"jaw":-0.75', '"jaw":-7.5')
    assert '"jaw":-7.5' in text
    Path(path).write_text(text)
    with pytest.raises(ProjectFileError, match="jaw"):
        project_io.read(path)
