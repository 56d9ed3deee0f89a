"""Menus and keyboard shortcuts, declared in one table and bound to the window's slots.

Transport keys follow video editors: Space play/pause, J/K/L shuttle, Left/Right one frame,
Shift+Left/Right one second, Home/End, I/O in and out points, Up/Down previous/next mark.
"""

from __future__ import annotations

import shiboken6
from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QAbstractSlider, QAbstractSpinBox, QComboBox, QLineEdit, QWidget

# (menu, name, text, shortcut, slot on the window); None as the name is a separator.
ACTIONS = (
    ("&File", "open", "&Open video...", QKeySequence.StandardKey.Open, "open_dialog"),
    ("&File", "open_project", "Open &project...", "Ctrl+Shift+O", "open_project_dialog"),
    ("&File", "save", "&Save project", QKeySequence.StandardKey.Save, "save_project"),
    ("&File", "save_as", "Save project &as...", "Ctrl+Shift+S", "save_project_as"),
    ("&File", None, None, None, None),
    ("&File", "export", "&Export video...", "Ctrl+E", "export_dialog"),
    ("&File", "export_landmarks", "Export &landmarks...", "", "export_landmarks_dialog"),
    (
        "&File",
        "export_measurements",
        "Export &measurements (JSON)...",
        "",
        "export_measurements_dialog",
    ),  # fmt: skip
    ("&File", None, None, None, None),
    ("&File", "add_to_queue", "Add to &queue...", "Ctrl+Shift+Q", "add_to_queue"),
    ("&File", "batch", "&Batch...", "Ctrl+B", "batch_dialog"),
    ("&File", "save_preset", "Save p&reset...", "", "save_preset_dialog"),
    ("&File", None, None, None, None),
    ("&File", "quit", "&Quit", QKeySequence.StandardKey.Quit, "close"),
    ("&Edit", "undo", "&Undo", QKeySequence.StandardKey.Undo, "undo"),
    ("&Edit", "redo", "&Redo", QKeySequence.StandardKey.Redo, "redo"),
    ("&Edit", "copy_prev", "Copy landmarks from &previous frame", "Ctrl+[", "copy_prev"),
    ("&Edit", "copy_next", "Copy landmarks from &next frame", "Ctrl+]", "copy_next"),
    ("&Edit", "revert", "Re&vert frame", "Ctrl+R", "revert_frame"),
    ("&Edit", "forehead", "&Forehead mode", "F", "toggle_forehead"),
    ("&Edit", "face_box", "Draw face &box (a face the analysis missed)", "B", "draw_face_box"),
    ("&Play", "play", "Play / pause", "Space", "toggle_play"),
    ("&Play", "shuttle_back", "Shuttle backwards", "J", "shuttle_back"),
    ("&Play", "shuttle_stop", "Stop", "K", "shuttle_stop"),
    ("&Play", "shuttle_fwd", "Shuttle forwards", "L", "shuttle_forward"),
    ("&Play", "prev_frame", "Previous frame", "Left", "prev_frame"),
    ("&Play", "next_frame", "Next frame", "Right", "next_frame"),
    ("&Play", "back_second", "Back one second", "Shift+Left", "back_second"),
    ("&Play", "fwd_second", "Forward one second", "Shift+Right", "forward_second"),
    ("&Play", "first", "First frame", "Home", "first_frame"),
    ("&Play", "last", "Last frame", "End", "last_frame"),
    ("&Play", "mark_in", "Set in point", "I", "mark_in"),
    ("&Play", "mark_out", "Set out point", "O", "mark_out"),
    ("&Play", "loop", "&Loop in/out", "Ctrl+L", "toggle_loop"),
    ("&Play", "prev_mark", "Previous mark", "Up", "prev_mark"),
    ("&Play", "next_mark", "Next mark", "Down", "next_mark"),
    ("&View", "fit", "&Fit frame", "Ctrl+0", "fit_view"),
    ("&View", "zoom_in", "Zoom &in", QKeySequence.StandardKey.ZoomIn, "zoom_in"),
    ("&View", "zoom_out", "Zoom &out", QKeySequence.StandardKey.ZoomOut, "zoom_out"),
)


def install(window) -> dict[str, QAction]:
    """Create the menus on ``window`` (a QMainWindow) and return the actions by name."""
    menus: dict[str, object] = {}
    actions: dict[str, QAction] = {}
    for menu_name, name, text, shortcut, slot in ACTIONS:
        menu = menus.get(menu_name)
        if menu is None:
            menu = menus[menu_name] = window.menuBar().addMenu(menu_name)
        if name is None:
            menu.addSeparator()
            continue
        action = QAction(text, window)
        if shortcut:
            action.setShortcut(QKeySequence(shortcut))
        action.triggered.connect(getattr(window, slot))
        menu.addAction(action)
        # Also on the window itself, so single-key shortcuts work with menus hidden.
        window.addAction(action)
        actions[name] = action
    window.recent_menu = menus["&File"].addMenu("Open &recent")
    keys = FocusedControlKeys(window)
    for control in window.findChildren(QWidget):  # the panels exist by now
        if isinstance(control, CONTROL_TYPES):
            control.installEventFilter(keys)
    return actions


#: Keys a focused slider, spin box, combo box or text field uses itself (a slider moves).
CONTROL_KEYS = frozenset(
    (Qt.Key.Key_Left, Qt.Key.Key_Right, Qt.Key.Key_Up, Qt.Key.Key_Down, Qt.Key.Key_Home,
     Qt.Key.Key_End, Qt.Key.Key_PageUp, Qt.Key.Key_PageDown)
)  # fmt: skip
CONTROL_TYPES = (QAbstractSlider, QAbstractSpinBox, QComboBox, QLineEdit)


class FocusedControlKeys(QObject):
    """Left/Right (and the other arrow keys, Home/End) on a focused slider or spin box move
    the control, not the frame: the control claims them before the window's shortcuts
    (a ShortcutOverride it accepts). Elsewhere they keep their transport meaning."""

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 (Qt API)
        if (
            event.type() == QEvent.Type.ShortcutOverride
            and event.key() in CONTROL_KEYS
            and not event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier
            and isinstance(obj, CONTROL_TYPES)
            and obj.isEnabled()
        ):
            event.accept()
        return False


def name_undo_steps(actions: dict[str, QAction], stack) -> None:
    """Edit > Undo / Redo name the step they would undo or redo ("Undo c 1.0 -> 1.3") and
    are disabled when there is none (``stack`` a QUndoStack)."""

    def show(*_) -> None:
        if not all(shiboken6.isValid(o) for o in (stack, actions["undo"], actions["redo"])):
            return  # the window is being destroyed (the stack emits while it clears)
        for name, verb, text, can in (
            ("undo", "&Undo", stack.undoText(), stack.canUndo()),
            ("redo", "&Redo", stack.redoText(), stack.canRedo()),
        ):
            actions[name].setText(f"{verb} {text}" if text else verb)
            actions[name].setEnabled(can)

    for signal in (stack.indexChanged, stack.undoTextChanged, stack.redoTextChanged,
                   stack.cleanChanged):  # fmt: skip
        signal.connect(show)
    show()
