"""The engine's measurements run in their quick modes and say what they should."""

import argparse

from tssw.bench import coherence, reconstruction, speed


def _args(module, *argv):
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_reconstruction_quick_prints_ours_beside_the_paper(capsys):
    res = reconstruction.run(_args(reconstruction, "--quick"))
    assert set(res["literal"]) == {"g1", "g2", "g3", "g4", "g5"}
    # MBA nearly interpolates, so under the literal protocol its error at the points is tiny
    assert all(row[0] < 1e-2 for row in res["literal"].values())
    assert "paper" in capsys.readouterr().out


def test_coherence_quick_tssw_reduces_jitter_against_per_frame_mba():
    res = coherence.run(_args(coherence, "--quick"))
    rows = {(r["head"], r["method"]): r for r in res["rows"]}
    for head in ("static", "moving"):
        assert rows[(head, "tssw b=5")]["jitter_ratio_vs_mba"] > 1.5
        assert rows[(head, "mba")]["undone"] < 0.1


def test_speed_quick_reports_every_stage():
    res = speed.run(_args(speed, "--quick", "--resolutions", "360p", "--methods", "tssw,mba"))
    tssw_row = next(r for r in res["rows"] if r["method"] == "tssw")
    assert tssw_row["cg_iterations"] >= 1
    assert tssw_row["total_ms"] > 0 and tssw_row["ratio_to_floor"] > 0
