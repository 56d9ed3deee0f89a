"""Two-way binding of a control to a setting of the project model, through the undo stack.

Every change the user makes is an undo step (:mod:`app.project.undo_params`): a slider drag
is one step from press to release, a run of key presses or typed values one step; changes
coming from the model (an undo, an opened project) update the control with its signals
blocked, so they never echo back as new steps.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, Qt, QTimer
from PySide6.QtGui import QUndoStack
from superqt import QLabeledDoubleSlider

from app.project import undo_params
from app.project.model import Project


def labeled_slider(lo: float, hi: float, decimals: int = 2) -> QLabeledDoubleSlider:
    slider = QLabeledDoubleSlider(Qt.Orientation.Horizontal)
    slider.setRange(lo, hi)
    slider.setDecimals(decimals)
    slider.setSingleStep(10**-decimals)
    return slider


_STEPS = {Qt.Key.Key_Right: 1, Qt.Key.Key_Up: 1, Qt.Key.Key_Left: -1, Qt.Key.Key_Down: -1,
          Qt.Key.Key_PageUp: 10, Qt.Key.Key_PageDown: -10}  # fmt: skip


class _Gesture(QObject):
    """The current mouse gesture on ``widget``: a token from press to release, else None.

    An event filter, so the token exists before the widget handles the press (the press
    itself moves a slider's value: it belongs to the drag's step). With ``keys_for`` (a
    superqt slider, whose own slider ignores the keyboard) the arrow keys, PageUp/Down and
    Home/End move it by a single step, ten steps, or to an end.
    """

    def __init__(self, widget, keys_for=None) -> None:
        super().__init__(widget)
        self.gesture = None
        self.keys_for = keys_for
        widget.installEventFilter(self)

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 (Qt API)
        kind = event.type()
        if kind == QEvent.Type.MouseButtonPress:
            self.gesture = undo_params.new_gesture()
        elif kind == QEvent.Type.MouseButtonRelease:
            QTimer.singleShot(0, self._end)  # after the release's own value change
        elif kind == QEvent.Type.KeyPress and self.keys_for is not None:
            return self._key(event.key())
        return False

    def _key(self, key) -> bool:
        s = self.keys_for
        if key in _STEPS:
            s.setValue(min(max(s.value() + _STEPS[key] * s.singleStep(), s.minimum()),
                           s.maximum()))  # fmt: skip
        elif key == Qt.Key.Key_Home:
            s.setValue(s.minimum())
        elif key == Qt.Key.Key_End:
            s.setValue(s.maximum())
        else:
            return False
        return True

    def _end(self) -> None:
        self.gesture = None


def bind(slider, stack: QUndoStack, project: Project, key: tuple) -> None:
    """Slider (or spin box) <-> setting ``key``; model ``params_changed`` -> slider."""
    inner = getattr(slider, "_slider", None)  # superqt: the slider inside the widget
    drag = _Gesture(inner, keys_for=slider) if inner is not None else _Gesture(slider)
    slider.setValue(undo_params.get(project, key))

    def changed(v) -> None:
        value = round(float(v), 4) if isinstance(v, float) else v
        undo_params.change(stack, project, key, value, drag.gesture)

    slider.valueChanged.connect(changed)

    def refresh(*_):
        value = undo_params.get(project, key)
        if abs(slider.value() - value) > 1e-9:
            slider.blockSignals(True)
            slider.setValue(value)
            slider.blockSignals(False)

    project.params_changed.connect(refresh)


def bind_choice(widget, stack: QUndoStack, project: Project, key: tuple, signal,
                convert=lambda v: v) -> None:  # fmt: skip
    """A discrete control (combo box, check box): each change ``signal(v)`` is one step of
    its own, ``convert(v)`` giving the setting's value."""
    signal.connect(lambda v: undo_params.change(stack, project, key, convert(v),
                                                mergeable=False))  # fmt: skip
