"""Editor: exporting while the landmark analysis runs never writes unedited frames silently."""

from __future__ import annotations

from PySide6.QtWidgets import QFileDialog, QMessageBox

from tests.app_fixtures import as_user, no_dangling_threads  # noqa: F401


def test_export_during_analysis_waits_for_it(qtbot, tmp_path, as_user, monkeypatch):  # noqa: F811
    start, answers = as_user
    out = tmp_path / "edited.mp4"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(out), ""))
    win = start([])
    p = win.project
    qtbot.waitUntil(lambda: p.info is not None and win.session.analysis_worker is not None,
                    timeout=60_000)  # fmt: skip
    assert not p.analysed.all()
    answers.answers["analysis not finished"] = QMessageBox.StandardButton.Yes
    win.export_dialog()
    (asked,) = [a for a in answers.asked if "analysis not finished" in a[1]]
    assert "exported unedited" in asked[2] and f"of {p.frame_count} frames" in asked[2]
    assert getattr(win, "export_job", None) is None, "nothing exported before the analysis"
    assert win.export_wait.isVisible()
    qtbot.waitUntil(lambda: getattr(win, "export_job", None) is not None, timeout=120_000)
    assert p.analysed.all(), "the export started before every frame had landmarks"
    assert not win.export_wait.isVisible()
    job = win.export_job
    qtbot.waitUntil(lambda: job.result is not None, timeout=180_000)
    assert job.result["frames"] == p.frame_count and out.exists()
