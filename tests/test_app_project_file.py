"""Project files from anywhere: the whole document is validated before anything is applied.

Every hostile file (hand-made corpus and a hypothesis fuzz of mutated projects) gives the
loader's own error with a one-line message, fast; from the editor's menu it is one dialog
and the open project is untouched.
"""

from __future__ import annotations

import copy
import json
import time
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.project import io as project_io
from app.project.schema import MAX_BYTES, ProjectFileError
from tests.app_fixtures import isolated_settings, no_dangling_threads, window  # noqa: F401

N = 12


def _project(qapp_=None):
    from app.project.model import ClipInfo, Project

    p = Project()
    p.set_clip(ClipInfo("/videos/clip.mp4", 64, 48, Fraction(25), N))
    rng = np.random.default_rng(1)
    pc = np.full((N, 68), 0.9)
    pc[8, 48:68] = 0.1  # a covered mouth: what the track smoother bridges
    p.set_detected(0, rng.uniform(0, 48, (N, 68, 2)), np.full(N, 0.9), point_confidence=pc)
    p.cuts.add(5)  # a new shot (the export and the render cache never smooth across it)
    p.detected[3] = np.nan  # a frame without a face
    p.set_landmark_edit(4, p.detected[4] + 1.5)
    fh = np.full((7, 2), np.nan)
    fh[:3] = [(10, 5), (20, 4), (30, 5)]
    p.set_forehead_edit(6, fh)
    p.set_mode("beauty")
    p.set_mode_param("strength", 0.25)
    p.set_params(alpha=1.5, beta=3.0, method="mba")
    p.set_out_point(9)
    p.set_in_point(2)
    p.set_frame(7)
    return p


@pytest.fixture
def valid(qapp):
    return project_io.to_dict(_project())


def _write(tmp_path, content, name="p.json"):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else json.dumps(content).encode())
    return str(path)


def test_round_trip_restores_everything(qapp, tmp_path):
    from app.project.model import Project

    p = _project()
    path = str(tmp_path / "work.json")
    project_io.save(p, path)
    data = project_io.read(path)
    q = Project()
    q.set_clip(p.info)
    project_io.apply(q, data)
    np.testing.assert_allclose(q.detected, p.detected, atol=1e-3)
    assert set(q.landmark_edits) == {4} and set(q.forehead_edits) == {6}
    np.testing.assert_allclose(q.forehead_edits[6], p.forehead_edits[6], atol=1e-3)
    assert (q.mode, q.mode_params["beauty"]["strength"]) == ("beauty", 0.25)
    assert (q.alpha, q.beta, q.method) == (1.5, 3.0, "mba")
    assert (q.in_point, q.out_point, q.current_frame) == (2, 9, 7)
    np.testing.assert_allclose(q.point_confidence, p.point_confidence)
    assert q.cuts == {5}
    assert not q.dirty


def _set(doc, path, value):
    d = doc
    for key in path[:-1]:
        d = d[key]
    d[path[-1]] = value
    return doc


HOSTILE = {
    "not utf-8": b'{"format": "tssw-studio-project", "x": "\xff\xfe"}',
    "empty": b"",
    "a list": b"[1, 2, 3]",
    "deep nesting": b"[" * 100_000 + b"]" * 100_000,
    "400-digit number": None,
    "1e400": None,
    "NaN alpha": None,
    "version as text": ("version", "2"),
    "no clip": None,
    "frame key past the clip": ("landmark_edits", {"99999": [[1.0, 2.0]] * 68}),
    "negative frame key": ("landmark_edits", {"-1": [[1.0, 2.0]] * 68}),
    "negative beta": ("beta", -1.0),
    "unknown method": ("method", "magic"),
    "unknown mode": ("mode", "sepia"),
    "wrong point count": ("landmark_edits", {"2": [[1.0, 2.0]] * 67}),
    "point as text": ("forehead_edits", {"1": [["a", 2.0]] * 7}),
    "mode param type": (("mode_params", "expression", "c"), "big"),
    "unknown mode param": (("mode_params", "makeup", "evil"), 1),
    "bool as number": (("mode_params", "makeup", "skin_only"), 1),
    "out before in": ("out_point", 1),
    "frame past the end": ("current_frame", N),
    "fps zero": (("clip", "fps"), [0, 1]),
    "frame count huge": (("clip", "frame_count"), 10**30),
    "newer version": ("version", 7),
    "cut past the clip": ("cuts", [N + 3]),
    "cut at frame 0": ("cuts", [0]),
    "short point confidence": (("landmarks", "2", "point_confidence"), [0.5] * 67),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_file_gives_one_line_error(tmp_path, valid, case):
    spec = HOSTILE[case]
    doc = copy.deepcopy(valid)
    if isinstance(spec, bytes):
        content = spec
    elif case == "400-digit number":
        content = json.dumps(doc).replace('"current_frame":7', '"current_frame":' + "9" * 400)
        content = content.replace('"current_frame": 7', '"current_frame": ' + "9" * 400).encode()
    elif case == "1e400":
        content = json.dumps(doc).replace('"alpha": 1.5', '"alpha": 1e400').encode()
    elif case == "NaN alpha":
        content = json.dumps(doc).replace('"alpha": 1.5', '"alpha": NaN').encode()
    elif case == "no clip":
        del doc["clip"]
        content = doc
    else:
        key, value = spec
        content = _set(doc, key if isinstance(key, tuple) else (key,), value)
    path = _write(tmp_path, content)
    t0 = time.perf_counter()
    with pytest.raises(ProjectFileError) as err:
        project_io.read(path)
    assert time.perf_counter() - t0 < 2.0
    msg = str(err.value)
    assert msg and "\n" not in msg and len(msg) < 400, msg
    if case == "newer version":
        assert "newer TSSW Studio" in msg


def test_oversized_file_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.json"
    with open(path, "wb") as fh:
        fh.truncate(MAX_BYTES + 1)  # sparse: nothing is written, nothing may be read
    t0 = time.perf_counter()
    with pytest.raises(ProjectFileError, match="too large"):
        project_io.read(str(path))
    assert time.perf_counter() - t0 < 0.5


def test_unreadable_paths(tmp_path):
    for path in (tmp_path, tmp_path / "missing.json"):
        with pytest.raises(ProjectFileError):
            project_io.read(str(path))


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4),
    max_leaves=12,
)  # fmt: skip


def _paths(doc, prefix=()):
    """Every (key path) in the document, down to the first point of each frame."""
    out = []
    items = doc.items() if isinstance(doc, dict) else list(enumerate(doc))[:2]
    for k, v in items:
        out.append((*prefix, k))
        if isinstance(v, dict | list):
            out.extend(_paths(v, (*prefix, k)))
    return out


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip
@given(data=st.data())
def test_fuzz_project_loader(qapp, tmp_path, valid, data):
    """Mutate a valid project (replace, delete or add values anywhere): the loader gives a
    complete document that applies cleanly, or its own one-line error; nothing else."""
    from app.project.model import ClipInfo, Project

    doc = copy.deepcopy(valid)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = data.draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[data.draw(st.text(max_size=6))] = data.draw(json_values)
        else:
            parent[path[-1]] = data.draw(json_values)
    raw = json.dumps(doc).encode()
    if data.draw(st.booleans()):
        cut = data.draw(st.integers(0, len(raw)))
        raw = raw[:cut] + data.draw(st.binary(max_size=4)) + raw[cut + 1 :]
    path = tmp_path / "fuzz.json"
    path.write_bytes(raw)
    try:
        loaded = project_io.read(str(path))
    except ProjectFileError as exc:
        assert "\n" not in str(exc)
        return
    clip = loaded["clip"]
    p = Project()
    p.set_clip(ClipInfo(clip["path"], clip["width"], clip["height"],
                        Fraction(*clip["fps"]), clip["frame_count"]))  # fmt: skip
    project_io.apply(p, loaded)
    for t in range(p.frame_count):
        assert p.landmarks(t).shape == (68, 2)
    assert np.isfinite(p.alpha) and p.alpha > 0 and np.isfinite(p.beta) and p.beta > 0
    assert 0 <= p.in_point <= p.out_point < p.frame_count


def test_hostile_project_from_the_menu_is_one_message(qtbot, window, tmp_path, valid):  # noqa: F811
    """Nothing of a bad file is applied: the open project stays as it was."""
    win = window
    before = (win.project.mode, win.project.alpha, win.project.info)
    doc = copy.deepcopy(valid)
    doc["landmark_edits"]["99999"] = [[1.0, 2.0]] * 68
    for content in (doc, b"\xff\xfe", {"format": "tssw-studio-project", "version": "2"}):
        win.messages.clear()
        assert not win.open_project(_write(tmp_path, content))
        assert len(win.messages) == 1 and win.messages[0][0] == "Cannot open the project"
        assert not win.session.opening
        assert (win.project.mode, win.project.alpha, win.project.info) == before


def test_moved_folder_finds_its_clip_by_the_relative_path(qapp, tmp_path):
    from app.project.model import ClipInfo, Project

    folder = tmp_path / "shoot"
    folder.mkdir()
    (folder / "clip.mp4").write_bytes(b"stand-in")
    p = Project()
    p.set_clip(ClipInfo(str(folder / "clip.mp4"), 64, 48, Fraction(25), N))
    project_io.save(p, str(folder / "work.json"))
    assert project_io.locate_clip(project_io.read(str(folder / "work.json")),
                                  str(folder / "work.json")) == str(folder / "clip.mp4")  # fmt: skip
    moved = tmp_path / "archive" / "shoot"
    moved.parent.mkdir()
    folder.rename(moved)
    data = project_io.read(str(moved / "work.json"))
    assert project_io.locate_clip(data, str(moved / "work.json")) == str(moved / "clip.mp4")
    (moved / "clip.mp4").unlink()
    assert project_io.locate_clip(data, str(moved / "work.json")) is None  # offer to relink


def test_schema_knows_every_mode_and_setting_of_the_editor():
    """A new mode or setting in the model must be added to the schema, or saved projects
    would not open again."""
    from app.project.model import MODE_DEFAULTS, MODES
    from app.project.schema import ModeParams

    assert ModeParams().model_dump() == MODE_DEFAULTS
    assert set(MODE_DEFAULTS) == set(MODES)
