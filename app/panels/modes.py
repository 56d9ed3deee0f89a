"""The mode picker and each mode's own controls (one small page per mode)."""

from __future__ import annotations

import os

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QPixmap, QUndoStack
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QRadioButton,
    QSizePolicy,
    QSpinBox,
    QStackedWidget,
    QVBoxLayout,
    QWidget,
)

from app.panels._binding import bind, bind_choice, labeled_slider
from app.project import undo_params
from app.project.model import MODES, Project
from app.views.viewer import to_pixmap
from tssw.modes.shape import CONTROLS as SHAPE_CONTROLS
from tssw.modes.shape import RANGE as SHAPE_RANGE

THUMB = 96  # px, the face thumbnails of the template and the source (app.workers.face_thumb)

LABELS = {
    "expression": "Expression",
    "beauty": "Beauty",
    "shape": "Shape",
    "makeup": "Makeup",
    "replacement": "Replacement",
}


TIPS = {
    "expression": "Exaggerate or neutralize the expression of the mouth and chin.",
    "beauty": "Move the face shape towards attractive faces of the training set.",
    "makeup": "Transfer skin and makeup from a face photo (the template).",
    "replacement": "Replace the face by the one of another clip (the source).",
    "shape": "Reshape the face with sliders (slimmer jaw, bigger eyes, ...).",
}


class ModePanel(QWidget):
    """Radio buttons pick the mode; the stacked page below holds that mode's settings.

    ``template_chosen(path)`` / ``source_chosen(path)``: a file picked in the dialogs; the
    window checks it before the project takes it.
    """

    template_chosen = Signal(str)
    source_chosen = Signal(str)

    def __init__(self, project: Project, stack: QUndoStack, parent=None) -> None:
        super().__init__(parent)
        self.project, self.stack = project, stack
        self._thumb_paths: dict[str, str | None] = {}
        self.thumb_workers: set = set()
        self.thumb_faces: dict[str, bool] = {}  # kind -> a face was found (for the caption)
        layout = QVBoxLayout(self)
        picker = QGridLayout()  # 3 a row: five labels do not fit one row of the dock
        self.buttons = QButtonGroup(self)
        for i, mode in enumerate(MODES):
            button = QRadioButton(LABELS[mode])
            button.setToolTip(TIPS.get(mode, ""))
            button.setObjectName(f"mode_{mode}")
            self.buttons.addButton(button, i)
            picker.addWidget(button, i // 3, i % 3)
        layout.addLayout(picker)
        self.pages = QStackedWidget()
        self.controls: dict[str, dict[str, QWidget]] = {}
        for mode in MODES:
            self.pages.addWidget(getattr(self, f"_page_{mode}")())
        layout.addWidget(self.pages)
        self.buttons.idClicked.connect(
            lambda i: undo_params.change(stack, project, ("mode",), MODES[i], mergeable=False)
        )
        project.mode_changed.connect(self._show_mode)
        project.params_changed.connect(self._refresh_files)
        project.params_changed.connect(self._refresh_choices)
        self._show_mode(project.mode)

    def _show_mode(self, mode: str) -> None:
        i = MODES.index(mode)
        self.buttons.button(i).setChecked(True)
        self.pages.setCurrentIndex(i)
        # The stack is as tall as the shown page (not the tallest), so the panels below
        # follow it closely instead of after a gap.
        for j in range(self.pages.count()):
            policy = QSizePolicy.Policy.Preferred if j == i else QSizePolicy.Policy.Ignored
            self.pages.widget(j).setSizePolicy(QSizePolicy.Policy.Preferred, policy)
        self.pages.adjustSize()
        self._refresh_files()

    def _param(self, mode: str, name: str):
        return self.project.mode_params[mode][name]

    def _slider(self, form, mode, name, label, lo, hi, decimals=2):
        slider = labeled_slider(lo, hi, decimals)
        slider.setObjectName(f"{mode}_{name}")
        bind(slider, self.stack, self.project, ("param", mode, name))
        form.addRow(label, slider)
        self.controls.setdefault(mode, {})[name] = slider
        return slider

    # ---- pages -------------------------------------------------------------------------
    def _page_expression(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        c = self._slider(form, "expression", "c", "c (exaggerate > 1)", 0.1, 3.0)
        c.setToolTip(
            "c > 1 exaggerates the expression (mouth and chin), c < 1 calms it, "
            "c = 1 leaves it unchanged."
        )
        form.addRow(QLabel("c < 1 neutralizes the mouth and chin, c = 1 leaves them."))
        return page

    def _page_beauty(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self._slider(form, "beauty", "strength", "strength", 0.0, 1.0)
        subset = QComboBox()
        subset.setObjectName("beauty_subset")
        for code, text in (("F", "female faces"), ("M", "male faces"), ("any", "all faces")):
            subset.addItem(text, code)
        subset.setCurrentIndex(max(0, subset.findData(self._param("beauty", "subset"))))
        bind_choice(subset, self.stack, self.project, ("param", "beauty", "subset"),
                    subset.currentIndexChanged, subset.itemData)  # fmt: skip
        form.addRow("training subset", subset)
        self.controls.setdefault("beauty", {})["subset"] = subset
        return page

    def _page_shape(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        for name, label, plus in SHAPE_CONTROLS:
            row = QWidget()
            box = QHBoxLayout(row)
            box.setContentsMargins(0, 0, 0, 0)
            slider = labeled_slider(*SHAPE_RANGE)
            slider.setObjectName(f"shape_{name}")
            slider.setToolTip(f"+1: {plus}")
            bind(slider, self.stack, self.project, ("param", "shape", name))
            reset = QPushButton("reset")
            reset.setObjectName(f"shape_{name}_reset")
            reset.clicked.connect(
                lambda _=False, n=name: undo_params.change(
                    self.stack, self.project, ("param", "shape", n), 0.0, mergeable=False
                )
            )
            box.addWidget(slider, 1)
            box.addWidget(reset)
            form.addRow(label, row)
            self.controls.setdefault("shape", {})[name] = slider
        form.addRow(QLabel("Each control in [-1, 1]; settings that would fold the warp are "
                           "limited."))  # fmt: skip
        return page

    def _page_makeup(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        choose = QPushButton("Choose template photo...")
        choose.clicked.connect(self.choose_template)
        form.addRow("template", self._file_row("template", choose))
        self._slider(form, "makeup", "detail", "skin detail", 0.0, 1.0)
        self._slider(form, "makeup", "colour", "colour", 0.0, 1.0)
        self._slider(form, "makeup", "smooth", "smoothing (skin-only)", 0.0, 1.0)
        skin = QCheckBox("skin-only smoothing (no template)")
        skin.setChecked(bool(self._param("makeup", "skin_only")))
        skin.setObjectName("makeup_skin_only")
        bind_choice(skin, self.stack, self.project, ("param", "makeup", "skin_only"),
                    skin.toggled, bool)  # fmt: skip
        self.controls["makeup"]["skin_only"] = skin
        form.addRow(skin)
        return page

    def _page_replacement(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        choose = QPushButton("Choose source clip...")
        choose.clicked.connect(self.choose_source)
        form.addRow("source", self._file_row("source", choose))
        offset = QSpinBox()
        offset.setObjectName("replacement_offset")
        offset.setRange(-100000, 100000)
        offset.setValue(int(self._param("replacement", "offset")))
        bind(offset, self.stack, self.project, ("param", "replacement", "offset"))
        auto = QCheckBox("retime automatically (DTW on mouth and eyes)")
        auto.setObjectName("replacement_auto")
        auto.setChecked(bool(self._param("replacement", "auto_offset")))
        bind_choice(auto, self.stack, self.project, ("param", "replacement", "auto_offset"),
                    auto.toggled, bool)  # fmt: skip
        auto.toggled.connect(lambda v: offset.setEnabled(not v))
        self.controls["replacement"] = {"offset": offset, "auto_offset": auto}
        offset.setEnabled(not auto.isChecked())
        form.addRow(auto)
        form.addRow("time offset (frames)", offset)
        return page

    def _refresh_choices(self) -> None:
        """Combo and check boxes follow the model (an undo, an opened project)."""
        subset = self.controls["beauty"]["subset"]
        i = subset.findData(self._param("beauty", "subset"))
        for box, want in (
            (self.controls["makeup"]["skin_only"], bool(self._param("makeup", "skin_only"))),
            (self.controls["replacement"]["auto_offset"],
             bool(self._param("replacement", "auto_offset"))),
        ):  # fmt: skip
            if box.isChecked() != want:
                box.blockSignals(True)
                box.setChecked(want)
                box.blockSignals(False)
        offset = self.controls["replacement"]["offset"]
        offset.setEnabled(not self.controls["replacement"]["auto_offset"].isChecked())
        if i >= 0 and subset.currentIndex() != i:
            subset.blockSignals(True)
            subset.setCurrentIndex(i)
            subset.blockSignals(False)

    # ---- the template photo and the source clip, with their faces as thumbnails ---------
    def _file_row(self, kind: str, choose: QPushButton) -> QWidget:
        row = QWidget()
        box = QHBoxLayout(row)
        box.setContentsMargins(0, 0, 0, 0)
        thumb = QLabel()
        thumb.setObjectName(f"{kind}_thumbnail")
        thumb.setFixedSize(THUMB + 4, THUMB + 4)
        thumb.setAlignment(Qt.AlignmentFlag.AlignCenter)
        thumb.setStyleSheet("QLabel { background: #202124; border: 1px solid #555; }")
        col = QVBoxLayout()
        label = QLabel()
        label.setObjectName(f"{kind}_label")
        label.setWordWrap(True)
        col.addWidget(label)
        col.addWidget(choose)
        col.addStretch(1)
        box.addWidget(thumb)
        box.addLayout(col, 1)
        setattr(self, f"{kind}_label", label)
        setattr(self, f"{kind}_thumb", thumb)
        self._thumb_paths[kind] = None
        return row

    def _refresh_files(self) -> None:
        t = self._param("makeup", "template")
        s = self._param("replacement", "source")
        for kind, path in (("template", t), ("source", s)):
            if path != self._thumb_paths[kind]:
                self._thumb_paths[kind] = path
                self.thumb_faces.pop(kind, None)
                self._load_thumbnail(kind, path)
            self._caption(kind, path)

    def _caption(self, kind: str, path: str) -> None:
        label = getattr(self, f"{kind}_label")
        if not path:
            label.setText("none: drop a face photo" if kind == "template" else "none: drop a video")
            return
        name = os.path.basename(path)
        no_face = self.thumb_faces.get(kind) is False
        label.setText(f"{name}\n(no face found in it)" if no_face else name)

    def wait_thumbnails(self, timeout_ms: int = 10_000) -> None:
        """Let running thumbnail workers finish (the window is closing)."""
        from app.workers.threads import wait_for

        for worker in list(self.thumb_workers):
            wait_for(worker, timeout_ms)

    def _load_thumbnail(self, kind: str, path: str) -> None:
        thumb = getattr(self, f"{kind}_thumb")
        thumb.setPixmap(QPixmap())
        thumb.setText("none" if not path else "finding\nthe face...")
        thumb.setToolTip("")
        if path:
            from app.workers import face_thumb
            from app.workers.threads import start_generator

            worker = start_generator(face_thumb.thumbnail, kind, path,
                                     on_yield=self._thumbnail_ready)  # fmt: skip
            self.thumb_workers.add(worker)
            worker.finished.connect(lambda w=worker: self.thumb_workers.discard(w))

    def _thumbnail_ready(self, item) -> None:
        kind, path, crop, found = item
        if path != self._thumb_paths.get(kind):
            return  # another file was chosen meanwhile
        thumb = getattr(self, f"{kind}_thumb")
        if crop is None:
            thumb.setText("cannot\nread")
            return
        thumb.setPixmap(to_pixmap(crop))
        thumb.setToolTip(path)
        self.thumb_faces[kind] = bool(found)
        self._caption(kind, path)

    def choose_template(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self, "Template photo", "", "Images (*.png *.jpg *.jpeg *.bmp)"
        )
        if path:
            self.template_chosen.emit(path)

    def choose_source(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self, "Source clip", "", "Videos (*.mp4 *.mov *.avi *.mpg *.mkv *.wmv)"
        )
        if path:
            self.source_chosen.emit(path)
