"""TSSW: temporal-spatial-smooth warping for video face editing (the engine).

The engine is a plain library (numpy, scipy, OpenCV, PyAV, dlib); it never imports Qt.
Coordinates everywhere are ``(x, y)`` pixels, 0-based, ``x`` along columns; images are
``(H, W, 3)`` uint8 BGR (OpenCV's order) unless a docstring says otherwise.
"""

from tssw.errors import Cancelled, LandmarkError, TsswError, VideoError
from tssw.lattice import LatticeGrid, bspline_basis
from tssw.mba import mba
from tssw.solver import StepInfo, tssw_energy, tssw_step
from tssw.warp import DEFAULT_ALPHA, DEFAULT_BETA, METHODS, Warper

__all__ = [
    "Cancelled",
    "DEFAULT_ALPHA",
    "DEFAULT_BETA",
    "LandmarkError",
    "LatticeGrid",
    "METHODS",
    "StepInfo",
    "TsswError",
    "VideoError",
    "Warper",
    "bspline_basis",
    "mba",
    "tssw_energy",
    "tssw_step",
]
__version__ = "0.1.0"
