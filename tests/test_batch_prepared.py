"""A split render's chunk: the parent's prepared track (tssw.batch_prepared) rendered by
pipeline.render_prepared, on the bundled sample with the real detector, warper and codecs."""

import os
import shutil

import numpy as np
import pytest

from tests._render_data import SAMPLE
from tssw import batch_prepared
from tssw.pipeline import clip_landmarks, prepare_clip, render, render_prepared
from tssw.video import open_video
from tssw.video.probe import build_index, cached_index, forget_index, seed_index


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    old = os.environ.get("TSSW_CACHE")
    os.environ["TSSW_CACHE"] = str(tmp_path_factory.mktemp("lmcache"))
    yield
    if old is None:
        del os.environ["TSSW_CACHE"]
    else:
        os.environ["TSSW_CACHE"] = old


def _frames(path):
    import av

    with av.open(str(path)) as c:
        return [(f.pts, f.to_ndarray(format="bgr24")) for f in c.decode(c.streams.video[0])]


def _prepared(video, folder):
    seq = clip_landmarks(video)
    with open_video(str(video)) as r:
        info = r.info
    clip, report = prepare_clip(seq, (info.height, info.width), float(info.fps))
    return batch_prepared.save(folder / "track.npz", video, clip, report, seq.found), report


def test_a_chunk_renders_its_range_as_the_whole_render_does(tmp_path):
    # the expression mode's neutral frame is found over the whole clip, outside the range
    clip_landmarks(SAMPLE)  # both from the cache (a fresh track is not rounded as stored)
    one = render(SAMPLE, tmp_path / "one.mp4", "expression", {"c": 1.4}, frame_range="30:60")
    path, report = _prepared(SAMPLE, tmp_path)
    indexed = build_index(str(SAMPLE))
    forget_index(str(SAMPLE))
    assert cached_index(str(SAMPLE)) is None
    clip, track, found = batch_prepared.load(path, SAMPLE)
    seeded = cached_index(str(SAMPLE))  # the chunk does not decode the whole stream again
    assert seeded is not indexed and build_index(str(SAMPLE)) is seeded
    assert np.array_equal(seeded.pts, indexed.pts) and seeded.time_base == indexed.time_base
    assert track == report and found.dtype == bool and len(found) == clip.n_frames
    two = render_prepared(SAMPLE, tmp_path / "two.mp4", "expression", {"c": 1.4}, clip=clip,
                          track=track, found=found, frame_range="30:60")  # fmt: skip
    assert (two["frames"], two["faces"], two["track"]) == (
        one["frames"],
        one["faces"],
        one["track"],
    )
    a, b = _frames(tmp_path / "one.mp4"), _frames(tmp_path / "two.mp4")
    assert len(a) == len(b) == 30 and one["faces"] > 0
    assert all(pa == pb and np.array_equal(fa, fb) for (pa, fa), (pb, fb) in zip(a, b, strict=True))
    # a chunk's video alone (the join carries the source's audio once): the same frames
    render_prepared(SAMPLE, tmp_path / "mute.mp4", "expression", {"c": 1.4}, clip=clip,
                    track=track, found=found, frame_range="30:60", audio=False)  # fmt: skip
    import av

    with av.open(str(tmp_path / "one.mp4")) as c1, av.open(str(tmp_path / "mute.mp4")) as c2:
        assert len(c1.streams.audio) == 1 and len(c2.streams.audio) == 0
    mute = _frames(tmp_path / "mute.mp4")
    assert all(
        pa == pb and np.array_equal(fa, fb) for (pa, fa), (pb, fb) in zip(a, mute, strict=True)
    )


def test_a_changed_file_is_indexed_again_and_a_foreign_track_refused(tmp_path):
    video = tmp_path / "clip.mpg"
    shutil.copy(SAMPLE, video)
    path, _ = _prepared(video, tmp_path)
    st = os.stat(video)
    os.utime(video, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # another file now
    forget_index(str(video))
    clip, track, found = batch_prepared.load(path, video)
    assert cached_index(str(video)) is None  # the track's index is of the file before
    ident, index = batch_prepared.known_index(video)  # indexed again, by decoding
    assert not seed_index(str(SAMPLE), ident, index)  # an index of another file is refused
    assert seed_index(str(video), ident, index) and cached_index(str(video)) is index
    short = tmp_path / "short.mp4"
    from tests._render_data import sample_frames, write_clip

    write_clip(short, sample_frames(20))
    with pytest.raises(ValueError, match="prepared track .* is not of"):
        render_prepared(short, tmp_path / "out.mp4", "expression", {"c": 1.4}, clip=clip,
                        track=track, found=found)  # fmt: skip
    assert not (tmp_path / "out.mp4").exists()
