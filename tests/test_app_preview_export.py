"""The editor's preview of a frame is the export's frame (issue: preview = export).

The preview worker's computer (``app.workers.engine.PreviewComputer``) and the export's
per-frame renderer (``tssw.pipeline.FrameRenderer`` on the sequence the export writes) get
the same landmarks with a hand correction, the same confidences (a covered mouth) and shot
cut; for the default method their frames, and the render cache's, must be identical bit
for bit, at any frame and in any order.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests._render_data import SAMPLE


def _track(points):
    """A track as the tracker reports one: a covered mouth (low per-point confidence) on
    frames 20-26, a frame of weak fit and a shot cut at frame 60."""
    from app.workers.track import TrackInfo

    n = len(points)
    conf = np.full(n, 0.9)
    conf[40] = 0.35
    pc = np.repeat(conf[:, None], 68, 1)
    pc[20:27, 48:68] = 0.05
    corrected = np.zeros(n, bool)
    corrected[30] = True
    return TrackInfo.frozen(conf, pc, corrected, cuts=(60,))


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
    from app.workers.render import ExportRenderer
    from tssw.pipeline import DEFAULT_METHOD, FrameRenderer, clip_landmarks, prepare_clip

    seq = clip_landmarks(SAMPLE)
    points = seq.points.copy()
    points[30, 48:60] += 1.5  # a hand correction of the lips at frame 30
    points.setflags(write=False)
    track = _track(points)
    spec = PreviewSpec(mode, tuple(sorted(params.items())), 0.8, 5.0, DEFAULT_METHOD,
                       points, {}, version=1, corrected=(30,), track=track)  # fmt: skip
    plain = PreviewSpec(mode, tuple(sorted(params.items())), 0.8, 5.0, DEFAULT_METHOD,
                        points, {}, version=2, corrected=(30,))  # fmt: skip
    reader, info = open_clip(str(SAMPLE))
    computer = PreviewComputer(reader, info)
    cache = ExportRenderer(spec, info)
    try:
        # What the export's child hands `tssw.pipeline.render`: the sequence with the
        # confidences, corrections and cut the tracker gave.
        exported = spec_sequence(info, spec, identify=False)
        assert exported.cuts == [60] and exported.corrected[30]
        assert np.array_equal(exported.point_confidence, track.point_confidence)
        clip, _ = prepare_clip(exported, (info.height, info.width), float(info.fps),
                               DEFAULT_METHOD)  # fmt: skip
        engine_mode = make_mode(mode, params)
        engine_mode.prepare(clip)
        renderer = FrameRenderer(clip, engine_mode, DEFAULT_METHOD, 0.8, 5.0)
        for t in (31, 12, 23, 30, 59, 61, 55):
            preview = computer.preview(FrameRequest(t, spec))
            want, edited = renderer.render(t, reader.frame(t))
            assert edited
            assert np.array_equal(preview.edited, want), f"frame {t}"
            assert np.array_equal(cache.render(t), want), f"render cache, frame {t}"
            assert not np.array_equal(want, reader.frame(t))  # the edit is visible
        # The track information matters: without it the covered mouth is followed.
        assert not np.array_equal(computer.preview(FrameRequest(23, plain)).edited,
                                  computer.preview(FrameRequest(23, spec)).edited)  # fmt: skip
    finally:
        computer.close()
        cache.close()


def test_new_slider_value_previews_fast_then_exact():
    """A new value of the edit (a slider move) prepares a new mode, whose fold guard has no
    per-frame limits yet: a fast first stage limits the frame alone, then the exact stage
    (the export's frame, coherent over the frames around). The fast stage leaves no trace in
    the exact one."""
    from app.workers.engine import FAST_GUARD, FrameRequest, PreviewComputer, PreviewSpec, open_clip
    from tssw.pipeline import DEFAULT_METHOD, clip_landmarks

    points = clip_landmarks(SAMPLE).points.copy()
    points.setflags(write=False)

    def spec(c):
        return PreviewSpec("expression", (("c", c),), 0.8, 5.0, DEFAULT_METHOD, points, {},
                           version=1)  # fmt: skip

    reader, info = open_clip(str(SAMPLE))
    computer, fresh = PreviewComputer(reader, info), PreviewComputer(*open_clip(str(SAMPLE)))
    try:
        request = FrameRequest(33, spec(2.2))
        assert computer.plan(request) == [FAST_GUARD, 0]
        fast = computer.preview(request, FAST_GUARD)
        exact = computer.preview(request, 0)
        assert fast.fast_guard and not exact.fast_guard and exact.per_frame
        assert computer.plan(request) == [0]  # prepared: the exact stage alone
        want = fresh.preview(request)
        assert np.array_equal(exact.edited, want.edited) and np.array_equal(exact.P, want.P)
        # both stages edit the frame the same way up to the guard's limit
        assert not np.array_equal(fast.edited, reader.frame(33))
        assert np.abs(fast.P - exact.P).max() < 0.5 * np.abs(exact.P - exact.Q).max() + 1e-9
    finally:
        computer.close()
        fresh.close()


def test_a_prepared_track_is_kept_by_content_for_every_consumer():
    # a slider's new spec leaves the track as it was: the smoothing is not done again
    import dataclasses
    from types import SimpleNamespace

    from app.workers.engine import PreviewSpec
    from app.workers.track import track_clip
    from tssw.pipeline import DEFAULT_METHOD, clip_landmarks

    points = clip_landmarks(SAMPLE).points.copy()
    points.setflags(write=False)
    info = SimpleNamespace(path="", width=360, height=288, frame_count=len(points), fps=25.0)
    spec = PreviewSpec("expression", (("c", 1.3),), 0.8, 5.0, DEFAULT_METHOD, points, {},
                       version=1, track=_track(points))  # fmt: skip
    clip, report = track_clip(spec, info)
    slider = dataclasses.replace(spec, mode_params=(("c", 1.9),), version=2)
    again, report2 = track_clip(slider, info)
    assert again is clip and report2 == report and report2 is not report
    assert not clip.points.flags.writeable  # shared by threads: read-only
    moved = points.copy()
    moved[10, 30] += 2.0  # a hand edit changes the track: prepared anew
    other, _ = track_clip(dataclasses.replace(spec, points=moved, version=3), info)
    assert other is not clip and not np.array_equal(other.points, clip.points, equal_nan=True)
