"""Entry point of ``tssw-studio``."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Start the editor; with no argument it opens the bundled sample clip."""
    from PySide6.QtWidgets import QApplication, QLabel

    app = QApplication.instance() or QApplication(sys.argv if argv is None else argv)
    label = QLabel("TSSW Studio: the editor arrives with issue 5.")
    label.resize(480, 120)
    label.show()
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
