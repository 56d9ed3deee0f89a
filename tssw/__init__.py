"""TSSW: temporal-spatial-smooth warping for video face editing (the engine).

The engine is a plain library (numpy, scipy, OpenCV, PyAV, dlib); it never imports Qt.
Coordinates everywhere are ``(x, y)`` pixels, 0-based, ``x`` along columns; images are
``(H, W, 3)`` uint8 BGR (OpenCV's order) unless a docstring says otherwise.
"""

from tssw.errors import Cancelled, LandmarkError, TsswError, VideoError

__all__ = ["Cancelled", "LandmarkError", "TsswError", "VideoError"]
__version__ = "0.1.0"
