"""TSSW: temporal-spatial-smooth warping for video face editing (the engine).

The engine is a plain library (numpy, scipy, OpenCV, PyAV, dlib); it never imports Qt.
Coordinates everywhere are ``(x, y)`` pixels, 0-based, ``x`` along columns; images are
``(H, W, 3)`` uint8 BGR (OpenCV's order) unless a docstring says otherwise.
"""

import os

# The engine's dense products are small (at most ~1000 x 120); a multi-threaded BLAS only
# spin-waits on them, and under load (decode and encode threads beside the solve, other
# processes) that turned a 0.9 ms surface into 48 ms, measured here. One BLAS thread, unless
# the user sets TSSW_BLAS_THREADS.
_BLAS_THREADS = int(os.environ.get("TSSW_BLAS_THREADS", "1"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", str(_BLAS_THREADS))

from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(_BLAS_THREADS, user_api="blas")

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
