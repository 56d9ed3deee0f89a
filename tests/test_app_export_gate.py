"""Editor: exporting while the landmark analysis runs never writes unedited frames silently."""

from __future__ import annotations

from PySide6.QtWidgets import QDialogButtonBox, QMessageBox

from tests.app_fixtures import as_user, no_dangling_threads  # noqa: F401


def test_export_during_analysis_waits_for_it(qtbot, tmp_path, as_user):  # noqa: F811
    start, answers = as_user
    out = tmp_path / "edited.mp4"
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
    assert getattr(win, "export_settings_dialog", None) is None
    assert win.export_wait.isVisible()
    # The export's settings are asked once the analysis is done.
    qtbot.waitUntil(lambda: getattr(win, "export_settings_dialog", None) is not None,
                    timeout=120_000)  # fmt: skip
    assert p.analysed.all(), "the export started before every frame had landmarks"
    assert not win.export_wait.isVisible()
    dialog = win.export_settings_dialog
    dialog.path.setText(str(out))
    dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Ok).click()
    job = win.export_job
    qtbot.waitUntil(lambda: job.result is not None, timeout=180_000)
    assert job.result["frames"] == p.frame_count and out.exists()
