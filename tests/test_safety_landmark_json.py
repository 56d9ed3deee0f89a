"""Hostile landmark JSON given to ``tssw render --landmarks``: each is refused with the
tool's own one-line error, exit 1, before any work, and no file changes. Plus a
property-based fuzz (hypothesis) of mutations of a real file."""

from __future__ import annotations

import copy
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests._render_data import sample_frames, write_clip
from tests._safety import one_line, snapshot
from tssw.cli import main
from tssw.errors import LandmarkError
from tssw.landmarks import io
from tssw.pipeline import clip_landmarks


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """A 6-frame clip of the sample's face, its valid landmarks document, a scratch folder."""
    d = tmp_path_factory.mktemp("lmjson")
    path = write_clip(d / "clip.mp4", sample_frames(6))
    good = d / "good.json"
    io.save_json(clip_landmarks(path, use_cache=False), str(good))
    return path, json.loads(good.read_text()), d


def _render_with(clip, text: str | bytes, capsys):
    path, _, d = clip
    lm = d / "hostile.json"
    lm.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = d / "out" / "o.mp4"
    out.unlink(missing_ok=True)
    before = snapshot(d)
    code = main(["render", str(path), "-o", str(out), "--mode", "expression", "--landmarks",
                 str(lm), "-y", "--range", "0:2"])  # fmt: skip
    err = capsys.readouterr().err
    after = snapshot(d)
    after.pop("out/o.mp4", None)  # the one file the user named
    assert after == before
    return code, err


def _mutated(doc, edit):
    d = copy.deepcopy(doc)
    edit(d)
    return json.dumps(d)


def _replace(doc, old, new):
    text = json.dumps(doc, separators=(",", ":"))
    assert old in text
    return text.replace(old, new, 1)


def _first_coordinate(doc, value: str):
    text = json.dumps(doc, separators=(",", ":"))
    i = text.index('"points":[[') + len('"points":[[')
    return text[:i] + value + text[text.index(",", i) :]


def _set(path, value):
    def edit(d):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value

    return edit


HOSTILE = {
    "400 digits": lambda doc: _replace(
        doc, '"track":0,"forehead"', '"track":' + "9" * 400 + ',"forehead"'
    ),
    "400-digit coordinate": lambda doc: _first_coordinate(doc, "1" * 400),
    "track 10**30": lambda doc: _mutated(doc, _set(["frames", 0, "track"], 10**30)),
    "fps 0/0": lambda doc: _mutated(doc, _set(["video", "fps"], "0/0")),
    "fps 1/0": lambda doc: _mutated(doc, _set(["video", "fps"], "1/0")),
    "fps number": lambda doc: _mutated(doc, _set(["video", "fps"], 25)),
    "video list": lambda doc: _mutated(doc, _set(["video"], [1, 2])),
    "width string": lambda doc: _mutated(doc, _set(["video", "width"], "360")),
    "frame_count huge": lambda doc: _mutated(doc, _set(["video", "frame_count"], 10**18)),
    "deep nesting": lambda doc: _replace(
        doc, '"meta":{', '"meta":{"x":' + "[" * 50000 + "]" * 50000 + ","
    ),
    "version string": lambda doc: _mutated(doc, _set(["version"], "2")),
    "version newer": lambda doc: _mutated(doc, _set(["version"], 99)),
    "version bool": lambda doc: _mutated(doc, _set(["version"], True)),
    "frames string": lambda doc: _mutated(doc, _set(["frames"], "x")),
    "67 points": lambda doc: _mutated(
        doc, _set(["frames", 1, "points"], doc["frames"][1]["points"][:67])
    ),
    "point of 3": lambda doc: _mutated(doc, _set(["frames", 1, "points", 0], [1, 2, 3])),
    "point strings": lambda doc: _mutated(doc, _set(["frames", 1, "points", 0], ["1", "2"])),
    "NaN literal": lambda doc: _first_coordinate(doc, "NaN"),
    "1e400": lambda doc: _first_coordinate(doc, "1e400"),
    "confidence 5": lambda doc: _mutated(doc, _set(["frames", 0, "confidence"], 5)),
    "corrected yes": lambda doc: _mutated(doc, _set(["frames", 0, "corrected"], "yes")),
    "anchor beyond": lambda doc: _mutated(doc, _set(["forehead_anchors"], [99999])),
    "anchor negative": lambda doc: _mutated(doc, _set(["forehead_anchors"], [-1])),
    "meta list": lambda doc: _mutated(doc, _set(["meta"], ["a"])),
    "frame missing points": lambda doc: _mutated(doc, lambda d: d["frames"][0].pop("points")),
    "one frame fewer": lambda doc: _mutated(doc, lambda d: d["frames"].pop()),
    "top-level list": lambda doc: "[1, 2, 3]",
    "empty": lambda doc: "",
    "not JSON": lambda doc: "frames: 1",
    "binary": lambda doc: b"\xff\xfe\x00\x01garbage\x80",
    "UTF-16": lambda doc: json.dumps(doc).encode("utf-16"),
    "too large": lambda doc: json.dumps(doc) + " " * (3 << 20),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_landmark_file_is_one_line_exit_1(clip, capsys, name):
    code, err = _render_with(clip, HOSTILE[name](clip[1]), capsys)
    assert code == 1, err
    line = one_line(err)
    assert line.startswith("tssw render: error: ") and len(line) < 400, line


def test_the_valid_file_renders(clip, capsys):
    code, err = _render_with(clip, json.dumps(clip[1]), capsys)
    assert code == 0, err


# -- fuzz -------------------------------------------------------------------------------------
JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**40), max_value=10**40)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)
KEYS = st.sampled_from(["format", "version", "layout", "video", "meta", "forehead_anchors",
                        "cuts", "frames"])  # fmt: skip


def _paths(doc, prefix=()):
    """Every key path of the document (frames limited to the first two)."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:2]):
            yield from _paths(v, (*prefix, i))


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data(), value=JSON)
def test_fuzz_mutated_landmark_files(clip, capsys, data, value):
    doc = clip[1]
    paths = [p for p in _paths(doc) if p]
    path = data.draw(st.sampled_from(paths))
    mutated = copy.deepcopy(doc)
    target = mutated
    for k in path[:-1]:
        target = target[k]
    if data.draw(st.booleans()) and isinstance(target, dict):
        del target[path[-1]]
    else:
        target[path[-1]] = value
    text = json.dumps(mutated, allow_nan=True)
    try:  # what the loader itself does with it: its own error type, one line
        io.load_json(_write(clip, text))
    except LandmarkError as exc:
        assert "\n" not in str(exc)
    code, err = _render_with(clip, text, capsys)
    assert code in (0, 1), err
    if code == 1:
        assert one_line(err).startswith("tssw render: error: ")


def _write(clip, text):
    p = clip[2] / "fuzz.json"
    p.write_text(text)
    return str(p)
