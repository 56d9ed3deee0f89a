"""Two-way binding of a superqt labeled slider to a value of the project model."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import Qt
from superqt import QLabeledDoubleSlider


def labeled_slider(lo: float, hi: float, decimals: int = 2) -> QLabeledDoubleSlider:
    slider = QLabeledDoubleSlider(Qt.Orientation.Horizontal)
    slider.setRange(lo, hi)
    slider.setDecimals(decimals)
    slider.setSingleStep(10**-decimals)
    return slider


def bind(slider, get: Callable[[], float], set_: Callable[[float], None], signal) -> None:
    """Slider -> ``set_``; model ``signal`` -> slider (signals blocked, so no echo loop)."""
    slider.setValue(get())
    slider.valueChanged.connect(lambda v: set_(round(float(v), 4)))

    def refresh(*_):
        value = get()
        if abs(slider.value() - value) > 1e-9:
            slider.blockSignals(True)
            slider.setValue(value)
            slider.blockSignals(False)

    signal.connect(refresh)
