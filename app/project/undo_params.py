"""Undoable settings: solver parameters, mode settings, the mode itself and keyframes.

One user gesture is one undo step, named by what it did ("c 1.0 -> 1.3"):

- a slider drag (press .. release) is one step, however many values it passed through;
- a run of key presses or typed values on one control merges into one step while the
  presses follow each other within :data:`MERGE_S` seconds (``QUndoCommand.mergeWith``);
  a run that comes back to where it started leaves no step;
- a mode switch, a combo box or check box change, and each keyframe added, changed,
  moved or deleted is a step of its own.

A setting is named by a key: ``("solver", "alpha" | "beta" | "method")``,
``("param", mode, name)`` for a mode's own setting, ``("mode",)`` for the mode.
Commands hold plain values (floats, strings, bools) before and after, so undo and redo
are exact whatever happened in between.
"""

from __future__ import annotations

import itertools
import os
import time

from PySide6.QtGui import QUndoCommand, QUndoStack

from app.project.model import Project

MERGE_S = 1.0  # key presses closer than this on one control are one undo step
_SETTING_ID = 0x7353  # QUndoStack only offers commands of the same id() to mergeWith
_gestures = itertools.count(1)


def new_gesture() -> int:
    """A fresh token for one drag: values pushed with the same token are one step."""
    return next(_gestures)


def get(project: Project, key: tuple):
    """The current value of setting ``key``."""
    if key[0] == "solver":
        return getattr(project, key[1])
    if key[0] == "param":
        return project.mode_params[key[1]][key[2]]
    if key[0] == "mode":
        return project.mode
    raise ValueError(f"unknown setting {key!r}")


def _set(project: Project, key: tuple, value) -> None:
    if key[0] == "solver":
        project.set_params(**{key[1]: value})
    elif key[0] == "param":
        project.set_mode_param(key[2], value, key[1])
    elif key[0] == "mode":
        project.set_mode(value)
    else:
        raise ValueError(f"unknown setting {key!r}")


def fmt(value) -> str:
    """A value as the step's name shows it: floats with at most 2 decimals (1.0, 1.25)."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        text = f"{value:.2f}".rstrip("0")
        return text + "0" if text.endswith(".") else text
    if isinstance(value, str) and value == "":
        return "none"
    if isinstance(value, str) and os.sep in value:
        return os.path.basename(value)  # a template photo's path
    return str(value)


def _label(key: tuple) -> str:
    return "mode" if key[0] == "mode" else key[-1]


class SetSetting(QUndoCommand):
    """Change one setting from ``before`` to ``after``.

    ``gesture``: the drag's token (:func:`new_gesture`), or None for a key press or typed
    value; ``mergeable``: False for discrete choices (modes, combo and check boxes).
    """

    def __init__(self, project: Project, key: tuple, before, after, gesture=None,
                 mergeable: bool = True) -> None:  # fmt: skip
        super().__init__()
        self.project, self.key = project, tuple(key)
        self.before, self.after = before, after
        self.gesture, self.mergeable = gesture, mergeable
        self.when = time.monotonic()
        self._name()

    def _name(self) -> None:
        self.setText(f"{_label(self.key)} {fmt(self.before)} -> {fmt(self.after)}")

    def id(self) -> int:  # noqa: A003 (Qt API)
        return _SETTING_ID

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 (Qt API)
        if not isinstance(other, SetSetting) or other.key != self.key:
            return False
        if not (self.mergeable and other.mergeable):
            return False
        same_drag = self.gesture is not None and other.gesture == self.gesture
        key_run = (self.gesture is None and other.gesture is None
                   and other.when - self.when < MERGE_S)  # fmt: skip
        if not (same_drag or key_run):
            return False
        self.after, self.when = other.after, other.when
        self._name()
        # Qt drops an obsolete command from the stack: the run ended where it began.
        self.setObsolete(self.after == self.before)
        return True

    def redo(self) -> None:
        _set(self.project, self.key, self.after)

    def undo(self) -> None:
        _set(self.project, self.key, self.before)


def change(stack: QUndoStack, project: Project, key: tuple, value, gesture=None,
           mergeable: bool = True) -> bool:  # fmt: skip
    """Set ``key`` to ``value`` as an undo step (merged into the previous one when it is
    the same drag or key run). False when the value is already the current one."""
    before = get(project, key)
    if before == value:
        return False
    stack.push(SetSetting(project, key, before, value, gesture, mergeable))
    return True


# ---- keyframes --------------------------------------------------------------------------
class SetKeys(QUndoCommand):
    """Replace the keys of one keyframed parameter: ``{frame: (value, ramp)}`` before and
    after (one add, change, move or delete)."""

    def __init__(self, project: Project, mode: str, param: str, before: dict, after: dict,
                 text: str) -> None:  # fmt: skip
        super().__init__(text)
        self.project, self.mode, self.param = project, mode, param
        self.before, self.after = dict(before), dict(after)

    def redo(self) -> None:
        self.project.replace_keys(self.mode, self.param, self.after)

    def undo(self) -> None:
        self.project.replace_keys(self.mode, self.param, self.before)


def _keys(project: Project, mode: str, param: str) -> dict:
    return dict(project.keyframes.get((mode, param), {}))


def set_key(stack: QUndoStack, project: Project, mode: str, param: str, t: int, value: float,
            ramp: str) -> None:  # fmt: skip
    """Add (or change) the key at frame ``t`` as one step; ValueError for a bad key
    (nothing pushed)."""
    before = _keys(project, mode, param)
    after = dict(before)
    after[int(t)] = (float(value), ramp)
    project.validate_keys(mode, param, after)
    if before.get(int(t)) == after[int(t)]:
        return
    verb = "Change" if int(t) in before else "Add"
    text = f"{verb} key {param} {fmt(float(value))} at frame {t}"
    stack.push(SetKeys(project, mode, param, before, after, text))


def remove_key(stack: QUndoStack, project: Project, mode: str, param: str, t: int) -> bool:
    """Delete the key at frame ``t`` as one step; False when there is none."""
    before = _keys(project, mode, param)
    if int(t) not in before:
        return False
    after = {k: v for k, v in before.items() if k != int(t)}
    stack.push(SetKeys(project, mode, param, before, after, f"Delete key {param} at frame {t}"))
    return True


def move_key(stack: QUndoStack, project: Project, mode: str, param: str, t: int,
             to: int) -> bool:  # fmt: skip
    """Move the key at frame ``t`` to frame ``to`` (replacing a key there) as one step;
    False when there is no key at ``t`` or it does not move."""
    before = _keys(project, mode, param)
    to = int(min(max(to, 0), max(project.frame_count - 1, 0)))
    if int(t) not in before or to == int(t):
        return False
    after = {k: v for k, v in before.items() if k != int(t)}
    after[to] = before[int(t)]
    stack.push(SetKeys(project, mode, param, before, after, f"Move key {param} {t} -> {to}"))
    return True
