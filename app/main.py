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
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Start the editor. An unsaved session left by a crash is offered back first; when the
    user recovers it, nothing else opens. Otherwise the argument (default: the bundled
    sample clip) opens."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from PySide6.QtWidgets import QApplication

    from app.window import MainWindow

    app = QApplication.instance() or QApplication([sys.argv[0]])
    app.setOrganizationName("TSSW")
    app.setApplicationName("TSSW Studio")
    window = MainWindow(allow_gl=not args.no_gl)
    window.show()
    if not window.offer_recovery():
        window.open_path(args.path or str(SAMPLE))
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
