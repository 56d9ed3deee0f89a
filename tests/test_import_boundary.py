"""The engine must stay usable without Qt: ``tssw`` never imports the GUI layer."""

import ast
import pathlib
import subprocess
import sys

FORBIDDEN = ("app", "PySide6", "pyqtgraph", "superqt", "shiboken6")
ENGINE = pathlib.Path(__file__).resolve().parents[1] / "tssw"


def test_no_gui_import_in_engine_source():
    offenders = []
    for path in ENGINE.rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                if name.split(".")[0] in FORBIDDEN:
                    offenders.append(f"{path.relative_to(ENGINE.parent)}:{node.lineno} {name}")
    assert not offenders, "engine imports the GUI layer:\n" + "\n".join(offenders)


def test_importing_engine_and_cli_loads_no_qt():
    code = (
        "import sys, tssw, tssw.cli; tssw.cli.build_parser(); "
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
