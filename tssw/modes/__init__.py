"""Editing modes: each turns landmarks into targets and composites the warped image.

``make_mode(name, **params)`` builds one by name (``expression``, ``beauty``, ``shape``,
``makeup``, ``replacement``); the protocol is in :mod:`tssw.modes.base`.
"""

from __future__ import annotations

from tssw.modes.base import Clip, Mode, find_neutral, warp_rows

MODE_NAMES = ("expression", "beauty", "makeup", "replacement", "shape")


def make_mode(name: str, **params) -> Mode:
    """Build a mode from its name and keyword parameters (validated; ValueError if bad)."""
    if name == "expression":
        from tssw.modes.expression import ExpressionMode, ExpressionParams

        return ExpressionMode(ExpressionParams(**params))
    if name == "beauty":
        from tssw.modes.beauty import BeautyMode, BeautyParams

        return BeautyMode(BeautyParams(**params))
    if name == "shape":
        from tssw.modes.shape import ShapeMode, ShapeParams

        return ShapeMode(ShapeParams(**params))
    if name == "makeup":
        from tssw.modes.makeup import MakeupMode, MakeupParams

        return MakeupMode(MakeupParams(**params))
    if name == "replacement":
        from tssw.modes.replacement import ReplacementMode, ReplacementParams

        return ReplacementMode(ReplacementParams(**params))
    raise ValueError(f"mode must be one of {', '.join(MODE_NAMES)}; got {name!r}")


__all__ = ["MODE_NAMES", "Clip", "Mode", "find_neutral", "make_mode", "warp_rows"]
