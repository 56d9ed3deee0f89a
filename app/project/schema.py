"""The project file's schema: every field of a TSSW Studio project, validated as a whole.

A project file comes from disk and may be anything (truncated, hand-edited, hostile). It is
checked here, completely, before anything of it reaches the editor: size first (a limit
before parsing), then JSON syntax, types, ranges and the cross-field rules (every frame key
inside the clip, in <= out). What passes is a plain dict with exactly the documented keys,
all of the right type; anything else raises :class:`ProjectFileError` with one line.

Layout (``version`` 1)::

    format "tssw-studio-project", version 1,
    clip {path, width, height, fps [num, den], frame_count, relative_path},
    current_frame, in_point, out_point, mode, mode_params {mode: {name: value}},
    alpha, beta, method, face_track (int or null), project_path (autosaves only),
    landmarks {"t": {points (68, 2), confidence, point_confidence (68,) or absent}},
    landmark_edits {"t": (68, 2)}, forehead_edits {"t": (7, 2)}, cuts [frames]

Points are ``[x, y]`` pixel pairs, ``null`` where missing.
"""

from __future__ import annotations

import os
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StringConstraints,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from tssw.errors import TsswError, location
from tssw.modes import MODE_NAMES
from tssw.modes.expression import C_MAX, C_MIN
from tssw.modes.shape import CONTROL_NAMES as SHAPE_CONTROLS
from tssw.modes.shape import RANGE as SHAPE_RANGE
from tssw.pipeline import DEFAULT_METHOD, METHODS

FORMAT = "tssw-studio-project"
VERSION = 1
MAX_BYTES = 100 * 1024 * 1024  # about 50,000 frames of landmarks (half an hour at 25 fps)
MAX_FRAMES = 10_000_000
MAX_SIDE = 1 << 15
ALPHA_RANGE = (0.0, 10.0)  # the editor's sliders: 0 < alpha <= 10, 0 < beta <= 50
BETA_RANGE = (0.0, 50.0)


class ProjectFileError(TsswError):
    """A project file cannot be read: the message says why, in one line."""


class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


Coord = Annotated[float, Field(ge=-1e6, le=1e6)] | None
Point = Annotated[list[Coord], Field(min_length=2, max_length=2)]
Points68 = Annotated[list[Point], Field(min_length=68, max_length=68)]
Points7 = Annotated[list[Point], Field(min_length=7, max_length=7)]
FrameKey = Annotated[str, StringConstraints(pattern=r"^(0|[1-9][0-9]{0,7})$")]
Path = Annotated[str, StringConstraints(max_length=4096)]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]


class Clip(_Strict):
    path: Annotated[str, StringConstraints(min_length=1, max_length=4096)]
    width: Annotated[int, Field(ge=1, le=MAX_SIDE)]
    height: Annotated[int, Field(ge=1, le=MAX_SIDE)]
    fps: tuple[Annotated[int, Field(ge=1, le=1_000_000)], Annotated[int, Field(ge=1, le=1_000_000)]]
    frame_count: Annotated[int, Field(ge=1, le=MAX_FRAMES)]
    relative_path: Path | None = None  # from the project file's folder (moved folders)

    @field_validator("path")
    @classmethod
    def _no_nul(cls, v: str) -> str:
        if "\0" in v:
            raise ValueError("the clip path holds a NUL character")
        return v


class Landmarks(_Strict):
    points: Points68
    confidence: Unit | None = None
    # per point, only where a part was covered (else the frame's confidence)
    point_confidence: Annotated[list[Unit], Field(min_length=68, max_length=68)] | None = None


class Expression(_Strict):
    c: Annotated[float, Field(gt=C_MIN, le=C_MAX)] = 1.3


class Beauty(_Strict):
    strength: Unit = 0.7
    subset: Literal["F", "M", "any"] = "F"


class Makeup(_Strict):
    template: Path = ""
    detail: Unit = 0.8
    colour: Unit = 0.6
    smooth: Unit = 0.7
    skin_only: bool = False


ShapeValue = Annotated[float, Field(ge=SHAPE_RANGE[0], le=SHAPE_RANGE[1])]
# One field per named control of tssw.modes.shape, each in [-1, 1], 0 by default.
Shape = create_model(
    "Shape", __base__=_Strict, **{name: (ShapeValue, 0.0) for name in SHAPE_CONTROLS}
)


class Replacement(_Strict):
    source: Path = ""
    offset: Annotated[int, Field(ge=-MAX_FRAMES, le=MAX_FRAMES)] = 0
    auto_offset: bool = True


class ModeParams(_Strict):
    expression: Expression = Expression()
    beauty: Beauty = Beauty()
    makeup: Makeup = Makeup()
    replacement: Replacement = Replacement()
    shape: Shape = Shape()


Ramp = Literal["linear", "ease"]
Key = tuple[
    Annotated[int, Field(ge=0, le=MAX_FRAMES)], Annotated[float, Field(ge=-1e3, le=1e3)], Ramp
]


class KeyframeTrack(_Strict):
    """The keys of one mode parameter (:mod:`tssw.keyframes`): ``[frame, value, ramp]``."""

    mode: Literal[MODE_NAMES]  # type: ignore[valid-type]
    param: Annotated[str, StringConstraints(max_length=64)]
    keys: Annotated[list[Key], Field(min_length=1, max_length=MAX_FRAMES)]

    @model_validator(mode="after")
    def _keyframable(self) -> KeyframeTrack:
        from tssw.keyframes import edit_weight

        edit_weight(self.mode, self.param, self.keys, 1)  # ValueError with the reason
        return self


class Document(_Strict):
    format: Literal["tssw-studio-project"]
    version: Annotated[int, Field(ge=1, le=VERSION)]
    clip: Clip
    current_frame: Annotated[int, Field(ge=0, le=MAX_FRAMES)] = 0
    in_point: Annotated[int, Field(ge=0, le=MAX_FRAMES)] = 0
    out_point: Annotated[int, Field(ge=0, le=MAX_FRAMES)] | None = None
    mode: Literal[MODE_NAMES]  # type: ignore[valid-type]
    mode_params: ModeParams = ModeParams()
    alpha: Annotated[float, Field(gt=ALPHA_RANGE[0], le=ALPHA_RANGE[1])] = 0.8
    beta: Annotated[float, Field(gt=BETA_RANGE[0], le=BETA_RANGE[1])] = 5.0
    method: Literal[tuple(METHODS)] = DEFAULT_METHOD  # type: ignore[valid-type]
    face_track: Annotated[int, Field(ge=0, le=1_000_000)] | None = None
    project_path: Path | None = None  # autosaves only: where the project was saved
    landmarks: dict[FrameKey, Landmarks] = {}
    landmark_edits: dict[FrameKey, Points68] = {}
    forehead_edits: dict[FrameKey, Points7] = {}
    keyframes: Annotated[list[KeyframeTrack], Field(max_length=64)] = []
    # frames where the analysis found a new shot
    cuts: Annotated[
        list[Annotated[int, Field(ge=1, le=MAX_FRAMES)]], Field(max_length=100_000)
    ] = []

    @model_validator(mode="after")
    def _inside_the_clip(self) -> Document:
        n = self.clip.frame_count
        for name in ("landmarks", "landmark_edits", "forehead_edits"):
            bad = [k for k in getattr(self, name) if int(k) >= n]
            if bad:
                raise ValueError(f"{name} has frame {bad[0]} but the clip has {n} frames")
        bad = [k[0] for track in self.keyframes for k in track.keys if k[0] >= n]
        if bad:
            raise ValueError(f"keyframes have frame {bad[0]} but the clip has {n} frames")
        out = n - 1 if self.out_point is None else self.out_point
        if not (self.in_point <= out < n):
            raise ValueError(f"in/out points {self.in_point}-{out} are outside 0-{n - 1}")
        if any(k >= n for k in self.cuts):
            raise ValueError(f"cuts have frame {max(self.cuts)} but the clip has {n} frames")
        if self.current_frame >= n:
            raise ValueError(f"current frame {self.current_frame} is past the clip's {n} frames")
        return self


def _first_error(exc: ValidationError) -> str:
    err = exc.errors(include_url=False)[0]
    where = location(err.get("loc", ()))  # the file's own keys, kept on one line
    msg = str(err.get("msg", "invalid")).replace("\n", " ").removeprefix("Value error, ")
    if err.get("type") == "json_invalid":
        return f"not valid JSON ({msg.removeprefix('Invalid JSON: ')})"
    if err.get("type") == "literal_error" and where == "format":
        return "not a TSSW Studio project file"
    text = f"{where}: {msg}" if where else msg
    return text if len(text) <= 160 else text[:157] + "..."


def _version_gate(raw: bytes, path: str) -> None:
    """A newer format gets its own message (not 'version must be <= 1')."""
    import json

    try:
        head = json.loads(raw)
    except (ValueError, RecursionError):
        return
    if isinstance(head, dict):
        v = head.get("version")
        if type(v) is int and v > VERSION and head.get("format") == FORMAT:
            raise ProjectFileError(
                f"{path} was written by a newer TSSW Studio (format version {v}, "
                f"this one reads up to {VERSION})"
            )


def load(path: str) -> dict:
    """Read and validate the project file ``path`` as a whole.

    Returns
    -------
    dict : the document with every key present (defaults filled in) and every value of
        its documented type and range; frame keys are still strings.

    Raises
    ------
    ProjectFileError : one line saying why the file is not a usable project.
    """
    try:
        size = os.stat(path).st_size
        if size > MAX_BYTES:
            raise ProjectFileError(
                f"{path} is {size / 2**20:.0f} MB: too large for a project file "
                f"(at most {MAX_BYTES // 2**20} MB)"
            )
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ProjectFileError(f"cannot read {path}: {exc.strerror or exc}") from exc
    if len(raw) > MAX_BYTES:
        raise ProjectFileError(f"{path} is too large for a project file")
    try:
        doc = Document.model_validate_json(raw)
    except ValidationError as exc:
        _version_gate(raw, path)
        raise ProjectFileError(f"{path} is not a usable project: {_first_error(exc)}") from None
    except (ValueError, RecursionError, OverflowError, MemoryError) as exc:
        raise ProjectFileError(f"{path} is not a usable project: {type(exc).__name__}") from None
    data = doc.model_dump()
    data["clip"]["fps"] = list(data["clip"]["fps"])
    if data["out_point"] is None:
        data["out_point"] = data["clip"]["frame_count"] - 1
    return data
