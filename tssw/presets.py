"""Presets: a named look (mode, its parameters, optionally the warper's method, alpha, beta).

A preset is a small versioned JSON file, validated whole when it is loaded (a pydantic
model for the document, the mode's own parameter dataclass for ``params``), so a typo or an
out-of-range value is refused before any clip is rendered::

    {"format": "tssw-preset", "version": 1, "name": "interview",
     "mode": "expression", "params": {"c": 1.3}, "beta": 5.0}

``method``, ``alpha`` and ``beta`` are optional: a preset that leaves them out renders with
the engine's defaults of the day. Paths in ``params`` (a makeup ``template``, a replacement
``source``, a beauty ``training_set``) are kept as given, except that a file beside the
preset (in its folder or below) is written relative to the preset's folder, and relative
paths are resolved against that folder on load, so a folder of preset + template can be
moved or copied to a render farm as a whole. Every problem is one :class:`PresetError`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, Literal

import pydantic

from tssw.errors import TsswError, location
from tssw.modes import MODE_NAMES
from tssw.pipeline import METHODS

FORMAT = "tssw-preset"
VERSION = 1
MAX_BYTES = 64 * 1024  # a preset is a few hundred bytes; anything this large is not one
PATH_PARAMS = ("template", "source", "training_set")


class PresetError(TsswError):
    """A preset cannot be read, validated or written: the message says why."""


def _params_class(mode: str):
    if mode == "expression":
        from tssw.modes.expression import ExpressionParams as cls
    elif mode == "beauty":
        from tssw.modes.beauty import BeautyParams as cls
    elif mode == "shape":
        from tssw.modes.shape import ShapeParams as cls
    elif mode == "makeup":
        from tssw.modes.makeup import MakeupParams as cls
    else:
        from tssw.modes.replacement import ReplacementParams as cls
    return cls


def _bounded(name: str, v: float | None) -> float | None:
    """The warper's own bounds on alpha and beta (and its message)."""
    from tssw.warp import MAX_ALPHA, MAX_BETA

    hi = MAX_ALPHA if name == "alpha" else MAX_BETA
    if v is not None and not (math.isfinite(v) and 0 < v <= hi):
        raise ValueError(f"{name} must be in (0, {hi:g}], got {v:g}")
    return v


class Preset(pydantic.BaseModel):
    """One preset (immutable). ``params`` are the keyword parameters of the mode."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True)

    format: Literal["tssw-preset"] = FORMAT
    version: Literal[1] = VERSION
    name: str | None = pydantic.Field(default=None, max_length=200)
    mode: Literal[MODE_NAMES]  # type: ignore[valid-type]
    params: dict[str, Any] = pydantic.Field(default_factory=dict)
    method: str | None = None
    alpha: float | None = None
    beta: float | None = None

    @pydantic.field_validator("method")
    @classmethod
    def _method(cls, v):
        if v is not None and v not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {v!r}")
        return v

    @pydantic.field_validator("alpha", "beta", mode="before")
    @classmethod
    def _number(cls, v, info):
        if isinstance(v, int) and not isinstance(v, bool):
            v = float(v)  # JSON writes 5.0 as 5
        return _bounded(info.field_name, v) if isinstance(v, float) else v

    @pydantic.model_validator(mode="after")
    def _mode_params(self):
        cls = _params_class(self.mode)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(self.params) - known)
        if unknown:
            raise ValueError(
                f"{self.mode} has no parameter {', '.join(unknown)} (it has {', '.join(sorted(known))})"
            )
        # The engine's own dataclass checks types and ranges (and that named files exist);
        # the preset keeps the converted values ("1.8" from a CSV cell becomes 1.8).
        value = pydantic.TypeAdapter(cls).validate_python(dict(self.params))
        params = {k: getattr(value, k) for k in self.params}
        params = {k: str(v) if isinstance(v, Path) else v for k, v in params.items()}
        object.__setattr__(self, "params", params)  # frozen model: set once, while validating
        return self

    def render_kwargs(self) -> dict:
        """Keyword arguments of :func:`tssw.pipeline.render` (``mode``, ``params`` and only
        the warper settings the preset sets)."""
        kw: dict = {"mode": self.mode, "params": dict(self.params)}
        for key in ("method", "alpha", "beta"):
            if getattr(self, key) is not None:
                kw[key] = getattr(self, key)
        return kw


def _message(exc: pydantic.ValidationError) -> str:
    err = exc.errors()[0]
    where = location(err.get("loc", ()))
    msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
    more = f" (and {len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
    if not where or msg.startswith(where.split(".")[-1] + " "):
        return msg + more  # the message names the field already
    return f"{where}: {msg}{more}"


def from_dict(data, base_dir=None, *, source: str | None = "preset") -> Preset:
    """Validate a preset document (a dict); relative paths are resolved against ``base_dir``.
    Messages start with ``source:`` (none when ``source`` is None)."""
    try:
        return _from_dict(data, base_dir, source or "preset")
    except PresetError as exc:
        if source is None:
            raise PresetError(str(exc).removeprefix("preset: ")) from None
        raise


def _from_dict(data, base_dir, source: str) -> Preset:
    if not isinstance(data, dict):
        raise PresetError(f"{source}: a preset is a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise PresetError(f"{source}: not a TSSW preset (format is {data.get('format')!r})")
    if isinstance(data.get("version"), int) and data["version"] > VERSION:
        raise PresetError(
            f"{source}: preset version {data['version']} is newer than this TSSW reads ({VERSION})"
        )
    data = dict(data)
    params = data.get("params")
    if isinstance(params, dict) and base_dir is not None:
        params = dict(params)
        for key in PATH_PARAMS:
            v = params.get(key)
            if isinstance(v, str) and v and not os.path.isabs(os.path.expanduser(v)):
                params[key] = os.path.normpath(os.path.join(str(base_dir), v))
        data["params"] = params
    try:
        return Preset.model_validate(data)
    except pydantic.ValidationError as exc:
        raise PresetError(f"{source}: {_message(exc)}") from None
    except (ValueError, OSError) as exc:  # a parameter's own check (a missing template, ...)
        raise PresetError(f"{source}: {exc}") from None


def load(path) -> Preset:
    """Read and validate a preset file (at most :data:`MAX_BYTES`)."""
    path = str(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_BYTES:
            raise PresetError(f"{path}: {size} bytes is too large for a preset ({MAX_BYTES} max)")
        with open(path, "rb") as f:
            text = f.read(MAX_BYTES + 1).decode("utf-8")
        data = json.loads(text)
    except PresetError:
        raise
    except FileNotFoundError:
        raise PresetError(f"{path}: no such preset file") from None
    except OSError as exc:
        raise PresetError(f"{path}: cannot read the preset ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise PresetError(f"{path}: not a text file") from None
    except json.JSONDecodeError as exc:
        raise PresetError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    return from_dict(data, os.path.dirname(os.path.abspath(path)), source=path)


def to_dict(preset: Preset, base_dir=None) -> dict:
    """The JSON content of ``preset``; files inside ``base_dir`` are written relative to it."""
    data = preset.model_dump(exclude_none=True)
    params = dict(data.get("params", {}))
    if base_dir is not None:
        base = os.path.realpath(str(base_dir))
        for key in PATH_PARAMS:
            v = params.get(key)
            if isinstance(v, str | Path) and str(v):
                full = os.path.realpath(str(v))
                if full.startswith(base + os.sep):
                    params[key] = os.path.relpath(full, base)
                else:
                    params[key] = str(v)
    data["params"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in params.items()}
    data["format"], data["version"] = FORMAT, VERSION
    return data


def save(preset: Preset, path, *, overwrite: bool = True) -> None:
    """Write ``preset`` to ``path`` (a .json; temporary file renamed into place,
    :mod:`tssw.outputs`)."""
    from tssw import outputs

    path = os.path.abspath(str(path))
    text = json.dumps(to_dict(preset, os.path.dirname(path)), indent=1) + "\n"
    try:
        outputs.write_text(path, text, "json", overwrite=overwrite)
    except TsswError as exc:
        raise PresetError(str(exc)) from None
