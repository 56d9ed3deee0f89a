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

from tssw.errors import Cancelled, LandmarkError, TsswError, VideoError  # noqa: E402

# The numeric parts load on first use, so ``import tssw.cli`` is quick and a Ctrl-C while
# the command line starts up lands inside its handler (exit 130, no traceback).
_LAZY = {
    "LatticeGrid": "tssw.lattice",
    "bspline_basis": "tssw.lattice",
    "mba": "tssw.mba",
    "StepInfo": "tssw.solver",
    "tssw_energy": "tssw.solver",
    "tssw_step": "tssw.solver",
    "DEFAULT_ALPHA": "tssw.warp",
    "DEFAULT_BETA": "tssw.warp",
    "METHODS": "tssw.warp",
    "Warper": "tssw.warp",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'tssw' has no attribute {name!r}")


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
