"""The editor's preview of a frame is the export's frame (issue: preview = export).

The preview worker's computer (``app.workers.engine.PreviewComputer``) and the export's
per-frame renderer (``tssw.pipeline.FrameRenderer`` on the sequence the export writes) get
the same landmarks with a hand correction; for the default method their frames must be
identical bit for bit, at any frame and in any order.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests._render_data import SAMPLE


@pytest.mark.parametrize("mode, params", [("expression", {"c": 1.4}),
                                          ("beauty", {"strength": 1.0, "subset": "F"})])  # fmt: skip
def test_preview_equals_export_frame(mode, params):
    from app.workers.engine import (
        FrameRequest,
        PreviewComputer,
        PreviewSpec,
        make_mode,
        open_clip,
        spec_sequence,
    )
    from tssw.pipeline import DEFAULT_METHOD, FrameRenderer, clip_landmarks, prepare_clip

    seq = clip_landmarks(SAMPLE)
    points = seq.points.copy()
    points[30, 48:60] += 1.5  # a hand correction of the lips at frame 30
    points.setflags(write=False)
    spec = PreviewSpec(mode, tuple(sorted(params.items())), 0.8, 5.0, DEFAULT_METHOD,
                       points, {}, version=1, corrected=(30,))  # fmt: skip
    reader, info = open_clip(str(SAMPLE))
    computer = PreviewComputer(reader, info)
    try:
        corrected = np.zeros(len(points), bool)
        corrected[30] = True
        exported = spec_sequence(info, spec, np.ones(len(points)), corrected)
        clip, _ = prepare_clip(exported, (info.height, info.width), float(info.fps),
                               DEFAULT_METHOD)  # fmt: skip
        engine_mode = make_mode(mode, params)
        engine_mode.prepare(clip)
        renderer = FrameRenderer(clip, engine_mode, DEFAULT_METHOD, 0.8, 5.0)
        for t in (31, 12, 30, 55):
            preview = computer.preview(FrameRequest(t, spec))
            want, edited = renderer.render(t, reader.frame(t))
            assert edited
            assert np.array_equal(preview.edited, want), f"frame {t}"
            assert not np.array_equal(want, reader.frame(t))  # the edit is visible
    finally:
        computer.close()
