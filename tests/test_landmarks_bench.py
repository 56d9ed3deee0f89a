"""``tssw bench landmarks --quick`` runs and reports every figure (needs the shared data)."""

import argparse
import os

import pytest

from tssw.bench import landmarks as bench

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data")


def _args(**kw):
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    return p.parse_args(["--quick", "--all-cores"] + [f"--{k}={v}" for k, v in kw.items()])


def test_without_data_it_says_so(tmp_path, capsys):
    assert "skipped" in bench.run(_args(data=tmp_path))
    assert "no benchmark data" in capsys.readouterr().out


@pytest.mark.skipif(not os.path.isdir(os.path.join(DATA, "videos")), reason="no shared data")
def test_quick_bench_reports_speed_accuracy_and_jitter(capsys):
    res = bench.run(_args(data=DATA))
    assert {r["size"] for r in res["speed"]} == {"360x288", "1280x720"}
    assert all(r["track_fps"] > 0 and r["frames"] > 0 for r in res["speed"])
    acc = res["accuracy"]
    assert len(acc["images"]) >= 10 and 0 < acc["detection_rate"] <= 1
    assert 0 < acc["nme_mean"] < 0.1
    (jit,) = res["jitter"]
    assert jit["still_frames"] > 10 and jit["jitter_raw_px"] > 0
    assert jit["jitter_one_euro_px"] < jit["jitter_raw_px"]
    out = capsys.readouterr().out
    assert "Speed with tracking" in out and "Accuracy" in out and "Jitter" in out


def test_tracking_bench_without_data_says_so(tmp_path, capsys):
    from tssw.bench import tracking

    p = argparse.ArgumentParser()
    tracking.add_arguments(p)
    assert "skipped" in tracking.run(p.parse_args(["--quick", f"--data={tmp_path}"]))
    assert "no benchmark data" in capsys.readouterr().out
