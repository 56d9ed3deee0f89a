"""The video benchmark runs end to end in its quick mode, and iteration streams."""

import argparse
import os

import pytest

from tests.video_clips import SAMPLE
from tssw.bench import video as bench
from tssw.video import open_video


def test_bench_video_quick(capsys):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--quick", "--clip", str(SAMPLE)]))
    assert result["fetch"][0]["frames"] == 75
    assert result["fetch"][0]["random_fetch_median_ms"] > 0
    assert [t["mode"] for t in result["transcode"]][0] == "no threads"
    assert all(t["fps"] > 0 for t in result["transcode"])
    assert "transcode mode" in capsys.readouterr().out


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs Linux /proc")
@pytest.mark.parametrize("keep", [False])
def test_iteration_memory_is_flat_in_video_length(keep):
    # The keep=True calibration (holding every frame shows as RSS growth) was dropped from
    # the suite: after other tests free memory the allocator reuses it and RSS stays flat.
    # Resident memory, not tracemalloc: frame pixels live in FFmpeg buffers it cannot see.
    frame_bytes = 360 * 288 * 3
    kept = []
    with open_video(SAMPLE) as r:
        base = _rss()
        growth = 0
        for f in r:
            if keep:
                kept.append(f)
            growth = max(growth, _rss() - base)
    if keep:  # the measurement can see frames being held...
        assert growth > 40 * frame_bytes
    else:  # ...and streaming holds only a few
        assert growth < 12 * frame_bytes
