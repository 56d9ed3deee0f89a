"""Entry point of ``tssw-studio``: ``tssw-studio [VIDEO | PROJECT.json]``."""

from __future__ import annotations

import argparse
import pathlib
import sys

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / "resources/sample/grid_bbaf2n.mpg"


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="tssw-studio", description="TSSW Studio editor")
    parser.add_argument("path", nargs="?", help="video or project file (default: the sample)")
    parser.add_argument("--no-gl", action="store_true", help="never build the 3D view")
    parser.add_argument("--debug", action="store_true",
                        help="full Python traces of expected errors too")  # fmt: skip
    return parser.parse_args(argv)


def install_error_hook(debug: bool = False) -> None:
    """Errors that reach the event loop: an expected one (a bad file, a failed write: the
    tool's own errors and OSError) is logged as one line, its trace only with ``--debug``;
    anything else is a bug and keeps its full trace."""
    import logging
    import traceback

    from tssw.errors import TsswError

    logging.basicConfig(level=logging.DEBUG if debug else logging.WARNING,
                        format="tssw-studio: %(levelname)s: %(message)s")  # fmt: skip
    log = logging.getLogger("tssw-studio")

    def hook(kind, value, tb) -> None:
        if issubclass(kind, TsswError | OSError) and not debug:
            log.error("%s", str(value).splitlines()[0] if str(value) else kind.__name__)
        else:
            log.error("%s", "".join(traceback.format_exception(kind, value, tb)).rstrip())

    sys.excepthook = hook


def main(argv: list[str] | None = None) -> int:
    """Start the editor. An unsaved session left by a crash is offered back first; when the
    user recovers it, nothing else opens. Otherwise the argument (default: the bundled
    sample clip) opens."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from PySide6.QtWidgets import QApplication

    from app.window import MainWindow

    install_error_hook(args.debug)
    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setOrganizationName("TSSW")
    app.setApplicationName("TSSW Studio")
    from app.termination import ended_by_signals

    window = MainWindow(allow_gl=not args.no_gl)
    window.show()
    if not window.offer_recovery():
        window.open_path(args.path or str(SAMPLE))
    from app.workers import analysis_process

    # the analysis child ends with the event loop, its queues freed (no "leaked semaphore")
    app.aboutToQuit.connect(analysis_process.stop)
    with ended_by_signals(app, window):  # SIGTERM, Ctrl-C: recovery kept, work stopped
        return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
