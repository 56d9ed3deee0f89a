"""The timer's autosave snapshots the project on the GUI thread and writes it (JSON, fsync,
rename) on a thread: a 300-frame clip's autosave held the GUI thread ~100 ms, the longest
stall during an export (issue 10). The file is complete when waited for, a clear after it
leaves nothing behind, and a failed write is reported at the next call."""

from __future__ import annotations

import os
import threading
from fractions import Fraction

import numpy as np
import pytest

from tests.app_fixtures import isolated_settings  # noqa: F401


def _project():
    from app.project.model import ClipInfo, Project

    p = Project()
    n = 40
    p.set_clip(ClipInfo("/videos/clip.mp4", 1280, 720, Fraction(30), n))
    p.set_detected(0, np.random.default_rng(0).uniform(0, 700, (n, 68, 2)), np.full(n, 0.9))
    p.set_in_point(5)  # unsaved work
    return p


def test_background_autosave(isolated_settings, tmp_path, monkeypatch):  # noqa: F811
    from app.project import files
    from app.project import io as project_io

    p = _project()
    saver = files.Autosave()
    saver.path = str(tmp_path / "recovery.tssw.json")
    threads = []
    write = project_io.write_document

    def spy(path, doc):
        threads.append(threading.current_thread())
        write(path, doc)

    monkeypatch.setattr(project_io, "write_document", spy)
    assert saver.write(p, background=True)
    saver.flush()
    assert threads and threads[-1] is not threading.main_thread()
    data = project_io.read(saver.path)
    assert data["in_point"] == 5 and len(data["landmarks"]) == 40
    # a clear right after a background write: the late write does not bring the file back
    assert saver.write(p, background=True)
    saver.clear()
    assert not os.path.exists(saver.path)
    # the synchronous write (autosave_now from the menu) is done when it returns
    assert saver.write(p)
    assert threads[-1] is threading.main_thread() and os.path.exists(saver.path)

    def full(path, doc):
        raise OSError("No space left on device")

    monkeypatch.setattr(project_io, "write_document", full)
    assert saver.write(p, background=True)
    with pytest.raises(OSError, match="No space"):
        saver.flush()
    saver.close()
