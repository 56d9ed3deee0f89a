"""Undo of parameters, mode switches and keyframes, driven through the window as a user
does (mouse drags and key presses on the real controls, Edit > Undo / Redo actions):
one step per slider drag or key run, named in the Edit menu ("Undo c 1.3 -> 2.1")."""

from __future__ import annotations

from PySide6.QtCore import QPoint, Qt

from app.project.undo_params import fmt

# Fixtures (pytest finds them as module globals): a window, isolated settings, no threads.
from tests.app_fixtures import (  # noqa: F401
    SAMPLE,
    drop_file,
    isolated_settings,
    no_dangling_threads,
    wait_open,
    window,
)


def _x_of(slider, value: float) -> int:
    """The pixel column of ``value`` on a superqt slider's inner slider."""
    inner = slider._slider
    f = (value - slider.minimum()) / (slider.maximum() - slider.minimum())
    return int(round(8 + f * (inner.width() - 16)))


def _drag(qtbot, slider, values) -> None:
    inner = slider._slider
    y = inner.height() // 2
    qtbot.mousePress(inner, Qt.MouseButton.LeftButton, pos=QPoint(_x_of(slider, values[0]), y))
    for v in values[1:]:
        qtbot.mouseMove(inner, QPoint(_x_of(slider, v), y))
    qtbot.mouseRelease(inner, Qt.MouseButton.LeftButton,
                       pos=QPoint(_x_of(slider, values[-1]), y))  # fmt: skip
    qtbot.wait(5)  # the drag's end is processed after the release


def _open(qtbot, win):
    drop_file(qtbot, win, SAMPLE)
    wait_open(qtbot, win)
    assert win.project.info is not None, win.messages


def test_a_slider_drag_and_a_key_run_are_one_named_step_each(qtbot, window):  # noqa: F811
    win = window
    _open(qtbot, win)
    p, stack = win.project, win.session.undo
    undo_action, redo_action = win.actions["undo"], win.actions["redo"]
    slider = win.mode_panel.controls["expression"]["c"]
    qtbot.waitUntil(lambda: slider._slider.isVisible() and slider._slider.width() > 50)
    n0 = stack.count()
    before = p.mode_params["expression"]["c"]
    frame = p.current_frame
    _drag(qtbot, slider, [before, 1.6, 2.4, 1.9, 2.1])
    after = p.mode_params["expression"]["c"]
    assert abs(after - 2.1) < 0.15 and stack.count() == n0 + 1, (after, stack.count())
    assert undo_action.text() == f"&Undo c {fmt(before)} -> {fmt(after)}"
    undo_action.trigger()
    assert p.mode_params["expression"]["c"] == before and abs(slider.value() - before) < 1e-9
    assert redo_action.text() == f"&Redo c {fmt(before)} -> {fmt(after)}"
    redo_action.trigger()
    assert p.mode_params["expression"]["c"] == after
    # A second drag is a second step.
    _drag(qtbot, slider, [after, 1.0])
    dragged = p.mode_params["expression"]["c"]
    assert stack.count() == n0 + 2 and dragged < after
    # Right on the focused slider moves the slider (not the frame); five presses in a
    # row are one step.
    slider._slider.setFocus()
    qtbot.waitUntil(slider._slider.hasFocus)
    for _ in range(5):
        qtbot.keyClick(slider._slider, Qt.Key.Key_Right)
    keyed = p.mode_params["expression"]["c"]
    assert p.current_frame == frame, "Right on a slider stepped the frame"
    assert abs(keyed - (dragged + 0.05)) < 1e-6 and stack.count() == n0 + 3, (keyed, dragged)
    assert undo_action.text() == f"&Undo c {fmt(dragged)} -> {fmt(keyed)}"
    # A key run that comes back where it began leaves no step.
    for key in (Qt.Key.Key_Left,) * 5:
        qtbot.keyClick(slider._slider, key)
    assert stack.count() == n0 + 2 and p.mode_params["expression"]["c"] == dragged
    # Everything undone: the original value, in the model and on the slider.
    while stack.canUndo():
        undo_action.trigger()
    assert p.mode_params["expression"]["c"] == before and abs(slider.value() - before) < 1e-9
    assert not undo_action.isEnabled() and undo_action.text() == "&Undo"


def test_mode_switch_and_discrete_controls_undo(qtbot, window):  # noqa: F811
    win = window
    _open(qtbot, win)
    p, stack = win.project, win.session.undo
    undo_action = win.actions["undo"]
    beauty = win.mode_panel.buttons.button(1)
    assert beauty.objectName() == "mode_beauty"
    qtbot.mouseClick(beauty, Qt.MouseButton.LeftButton)
    assert p.mode == "beauty" and undo_action.text() == "&Undo mode expression -> beauty"
    subset = win.mode_panel.controls["beauty"]["subset"]
    subset.setCurrentIndex(subset.findData("M"))
    assert p.mode_params["beauty"]["subset"] == "M"
    assert undo_action.text() == "&Undo subset F -> M"
    win.solver_panel.method.setCurrentIndex((win.solver_panel.method.currentIndex() + 1) % 2)
    method = p.method
    assert undo_action.text().startswith("&Undo method ") and method in undo_action.text()
    undo_action.trigger()
    assert p.method != method and win.solver_panel.method.currentText() == p.method
    undo_action.trigger()
    assert p.mode_params["beauty"]["subset"] == "F" and subset.currentData() == "F"
    undo_action.trigger()
    assert p.mode == "expression" and win.mode_panel.buttons.button(0).isChecked()
    assert win.mode_panel.pages.currentIndex() == 0
    win.actions["redo"].trigger()
    assert p.mode == "beauty" and beauty.isChecked()
    assert stack.count() == 3


def test_keyframe_add_move_delete_are_steps(qtbot, window):  # noqa: F811
    from app.views.timeline import RULER_H, THUMB_H

    win = window
    _open(qtbot, win)
    p, panel, tl = win.project, win.keyframe_panel, win.timeline
    undo_action = win.actions["undo"]
    slider = win.mode_panel.controls["expression"]["c"]
    p.set_frame(10)
    panel.set_key.click()
    assert p.keys("expression", "c") == [(10, 1.3, "linear")]
    assert undo_action.text() == "&Undo Add key c 1.3 at frame 10"
    p.set_frame(30)
    slider.setValue(2.0)
    panel.set_key.click()
    assert undo_action.text() == "&Undo Add key c 2.0 at frame 30"
    panel.ramp.setCurrentText("ease")
    panel.set_key.click()
    assert undo_action.text() == "&Undo Change key c 2.0 at frame 30"
    # Drag the diamond of frame 30 to frame 50 on the timeline.
    qtbot.waitUntil(lambda: tl.isVisible() and tl.width() > 200)
    y = int(RULER_H + THUMB_H / 2)
    qtbot.mousePress(tl, Qt.MouseButton.LeftButton, pos=QPoint(int(tl._x(30)), y))
    qtbot.mouseMove(tl, QPoint(int(tl._x(40)), y))
    qtbot.mouseMove(tl, QPoint(int(tl._x(50)), y))
    qtbot.mouseRelease(tl, Qt.MouseButton.LeftButton, pos=QPoint(int(tl._x(50)), y))
    assert p.keys("expression", "c") == [(10, 1.3, "linear"), (50, 2.0, "ease")]
    assert undo_action.text() == "&Undo Move key c 30 -> 50" and p.current_frame == 50
    p.set_frame(10)
    panel.remove_key.click()
    assert p.keys("expression", "c") == [(50, 2.0, "ease")]
    assert undo_action.text() == "&Undo Delete key c at frame 10"
    undo_action.trigger()
    assert p.keys("expression", "c") == [(10, 1.3, "linear"), (50, 2.0, "ease")]
    undo_action.trigger()
    assert p.keys("expression", "c") == [(10, 1.3, "linear"), (30, 2.0, "ease")]
    assert tl.key_frames() == [10, 30]
    undo_action.trigger()
    assert p.keys("expression", "c") == [(10, 1.3, "linear"), (30, 2.0, "linear")]
    undo_action.trigger()  # the key at 30
    undo_action.trigger()  # c 1.3 -> 2.0
    assert p.keys("expression", "c") == [(10, 1.3, "linear")] and slider.value() == 1.3
    undo_action.trigger()
    assert p.keys("expression", "c") == [] and not undo_action.isEnabled()
