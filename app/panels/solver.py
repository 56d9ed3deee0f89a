"""Solver parameters (alpha, beta, method) and view controls (view, overlays, MBA compare)."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QRadioButton,
    QWidget,
)

from app.panels._binding import bind, bind_choice, labeled_slider
from app.project.model import METHODS, Project
from app.views.viewer import VIEWS

OVERLAYS = (
    ("landmarks", "landmarks Q_t"),
    ("targets", "targets P_t + arrows"),
    ("region", "face region"),
    ("forehead", "forehead points"),
    ("lattice", "lattice grid"),
)


class SolverPanel(QWidget):
    """alpha and beta as labeled sliders with spin boxes; the method for comparison."""

    def __init__(self, project: Project, stack: QUndoStack, parent=None) -> None:
        super().__init__(parent)
        form = QFormLayout(self)
        self.alpha = labeled_slider(0.01, 10.0)
        self.alpha.setObjectName("alpha")
        bind(self.alpha, stack, project, ("solver", "alpha"))
        self.beta = labeled_slider(0.01, 50.0)
        self.beta.setObjectName("beta")
        bind(self.beta, stack, project, ("solver", "beta"))
        self.method = QComboBox()
        self.method.setObjectName("method")
        self.method.addItems(list(METHODS))
        self.method.setCurrentText(project.method)
        bind_choice(self.method, stack, project, ("solver", "method"),
                    self.method.currentTextChanged)  # fmt: skip

        def show_method() -> None:
            if self.method.currentText() != project.method:
                self.method.blockSignals(True)
                self.method.setCurrentText(project.method)
                self.method.blockSignals(False)

        project.params_changed.connect(show_method)
        self.alpha.setToolTip(
            "alpha: how smooth the warp is in space. Higher: softer, wider "
            "deformation; lower: follows each landmark more tightly."
        )
        self.beta.setToolTip(
            "beta: how closely the warp follows the edited landmarks versus "
            "the previous frame. Higher: sharper edit, more risk of flicker."
        )
        self.method.setToolTip("\n".join(f"{name}: {text}" for name, text in METHODS.items()))
        for i, text in enumerate(METHODS.values()):
            self.method.setItemData(i, text, Qt.ItemDataRole.ToolTipRole)
        form.addRow("alpha (smoothness)", self.alpha)
        form.addRow("beta (feature fit)", self.beta)
        form.addRow("method", self.method)
        self.status = QLabel("")
        self.status.setObjectName("preview_status")
        self.status.setWordWrap(True)
        form.addRow(self.status)


class ViewPanel(QWidget):
    """Which image the viewer shows and which overlays are drawn."""

    view_changed = Signal(str)
    overlay_toggled = Signal(str, bool)
    compare_toggled = Signal(bool)

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        grid = QGridLayout(self)
        row = QHBoxLayout()
        self.views = QButtonGroup(self)
        for i, view in enumerate(VIEWS):
            button = QRadioButton(view)
            button.setObjectName(f"view_{view}")
            self.views.addButton(button, i)
            row.addWidget(button)
        self.views.button(VIEWS.index("split")).setChecked(True)
        self.views.idClicked.connect(lambda i: self.view_changed.emit(VIEWS[i]))
        grid.addLayout(row, 0, 0, 1, 2)
        self.compare = QCheckBox("left side: per-frame MBA (vs TSSW)")
        self.compare.setObjectName("compare_mba")
        self.compare.toggled.connect(self.compare_toggled)
        grid.addWidget(self.compare, 1, 0, 1, 2)
        self.toggles: dict[str, QCheckBox] = {}
        for i, (name, label) in enumerate(OVERLAYS):
            box = QCheckBox(label)
            box.setChecked(name != "lattice")
            box.toggled.connect(lambda v, n=name: self.overlay_toggled.emit(n, v))
            self.toggles[name] = box
            grid.addWidget(box, 2 + i // 2, i % 2)
