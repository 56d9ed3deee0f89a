"""The landmark JSON schema: a whole file is checked before anything is built from it.

:func:`read_document` reads a ``tssw-landmarks`` file (size-limited, parsed by pydantic's
Rust JSON parser, so deep nesting and 400-digit numbers are errors, not crashes) and
validates every field against :class:`Document` (strict types, finite numbers inside the
ranges a video can have, ``fps`` a positive fraction, frame indices inside the clip).
Everything wrong is a :class:`~tssw.errors.LandmarkError` whose message is one line naming
the file, the place (``frames.12.points``) and the problem.
"""

from __future__ import annotations

import os
import re
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from pydantic_core import from_json

from tssw.errors import LandmarkError, location

FORMAT = "tssw-landmarks"
#: Bytes a frame may take in a file (the tool writes ~1.5 kB; pretty-printed ~5 kB).
BYTES_PER_FRAME = 16 << 10
#: A file larger than this is refused before it is read.
MAX_BYTES = 1 << 30
MAX_FRAMES = 10**8  # 38 days at 30 fps
MAX_COORD = 1e6  # pixels; a frame is at most 65536 wide

Coord = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD, allow_inf_nan=False)]
Point = Annotated[list[Coord | None], Field(min_length=2, max_length=2)]
Unit = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Index = Annotated[int, Field(ge=0, lt=MAX_FRAMES)]
_FPS = re.compile(r"^\s*(\d{1,10})\s*(?:/\s*(\d{1,10})\s*)?$")


class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="ignore")


class Video(_Strict):
    """``"video"``: the identity of the clip the landmarks belong to."""

    name: Annotated[str, Field(max_length=4096)] = ""
    width: Annotated[int, Field(ge=1, le=65536)]
    height: Annotated[int, Field(ge=1, le=65536)]
    frame_count: Annotated[int, Field(ge=0, le=MAX_FRAMES)]
    fps: str
    content_hash: Annotated[str, Field(max_length=256)] | None = None

    @field_validator("fps")
    @classmethod
    def _positive_fraction(cls, v: str) -> str:
        m = _FPS.match(v)
        if not m or int(m.group(1)) == 0 or (m.group(2) is not None and int(m.group(2)) == 0):
            raise ValueError(f"fps must be a positive fraction such as 30000/1001, got {v[:40]!r}")
        return v


class Frame(_Strict):
    """One entry of ``"frames"``."""

    points: Annotated[list[Point], Field(min_length=68, max_length=68)] | None
    confidence: Unit = 0.0
    track: Annotated[int, Field(ge=-1, le=2**31 - 1)] = -1
    forehead: Annotated[list[Point], Field(min_length=7, max_length=7)] | None = None
    corrected: bool = False
    point_confidence: Annotated[list[Unit], Field(min_length=68, max_length=68)] | None = None


class Document(_Strict):
    """A whole ``tssw-landmarks`` file (unknown keys are ignored, for newer minor fields)."""

    format: Literal["tssw-landmarks"]
    version: Annotated[int, Field(ge=1)]
    layout: Literal["ibug68"] = "ibug68"
    video: Video
    meta: dict | None = None
    forehead_anchors: list[Index] = []
    cuts: list[Index] = []
    frames: Annotated[list[Frame], Field(max_length=MAX_FRAMES)]


def _where(err: dict) -> str:
    return location(err.get("loc", ())) or "the document"


def read_document(path: str, version: int, frame_count: int | None = None) -> dict:
    """Read and validate a landmarks file; return its JSON as plain Python objects.

    Parameters
    ----------
    path : str
    version : int
        The newest format version this program reads.
    frame_count : int, optional
        The video's frame count when known: the file may be at most
        :data:`BYTES_PER_FRAME` per frame (plus 1 MiB).

    Raises
    ------
    LandmarkError
        One line: missing, too large, not JSON, not this format, a newer version, or the
        first field that does not fit (and how many more do not).
    """
    try:
        size = os.path.getsize(path)
    except FileNotFoundError:
        raise LandmarkError(f"landmarks file not found: {path}") from None
    except OSError as exc:
        raise LandmarkError(f"{path}: cannot read ({exc.strerror})") from None
    limit = (
        MAX_BYTES
        if frame_count is None
        else min(MAX_BYTES, (1 << 20) + BYTES_PER_FRAME * frame_count)
    )
    if size > limit:
        raise LandmarkError(
            f"{path} is {size / 1e6:.1f} MB, more than a landmarks file of "
            f"{'this clip' if frame_count is not None else 'any clip'} can be "
            f"({limit / 1e6:.1f} MB)"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read()
        doc = from_json(data, allow_inf_nan=False, cache_strings=False)
    except IsADirectoryError:
        raise LandmarkError(f"{path} is a folder, not a landmarks file") from None
    except OSError as exc:
        raise LandmarkError(f"{path}: cannot read ({exc.strerror})") from None
    except ValueError as exc:  # not JSON, bad UTF-8, nested too deep, number too large
        text = str(exc).splitlines()[0][:120]
        raise LandmarkError(f"{path} is not a landmarks JSON file ({text})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise LandmarkError(f"{path} is not a tssw landmarks file (no 'format': '{FORMAT}')")
    v = doc.get("version")
    if type(v) is not int or not 1 <= v <= version:
        shown = repr(v)[:40]
        raise LandmarkError(
            f"{path} has landmarks format version {shown}; "
            f"this program reads version {version} or older"
        )
    try:
        model = Document.model_validate(doc)
    except ValidationError as exc:
        errors = exc.errors(include_url=False, include_input=False)
        first = errors[0]
        more = f" (and {len(errors) - 1} more problems)" if len(errors) > 1 else ""
        msg = str(first.get("msg", "invalid")).splitlines()[0][:160]
        msg = msg.removeprefix("Value error, ")
        raise LandmarkError(
            f"{path} is a malformed landmarks file: {_where(first)}: {msg}{more}"
        ) from None
    n = len(model.frames)
    if n != model.video.frame_count:
        raise LandmarkError(
            f"{path} is inconsistent: {n} frames for a {model.video.frame_count}-frame video"
        )
    for name in ("forehead_anchors", "cuts"):
        bad = [k for k in getattr(model, name) if k >= n]
        if bad:
            raise LandmarkError(f"{path}: {name}: frame {bad[0]} is beyond the {n} frames")
    return doc
