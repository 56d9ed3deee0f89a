"""The video benchmark runs end to end in its quick mode, and iteration streams."""

import argparse
import tracemalloc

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


def test_iteration_memory_is_flat_in_video_length():
    frame_bytes = 360 * 288 * 3
    with open_video(SAMPLE) as r:
        tracemalloc.start()
        count = 0
        for _ in r:
            count += 1
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert count == 75
    assert peak < 8 * frame_bytes  # 75 frames kept would be 75 * frame_bytes
