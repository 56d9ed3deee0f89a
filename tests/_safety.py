"""Helpers for the data-safety tests: the ``tssw`` command as a process, small file systems,
snapshots of a folder (to prove that no file the user did not name changed)."""

from __future__ import annotations

import hashlib
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
# The console script's own code (pyproject: tssw = "tssw.cli:main").
ENTRY = "import sys; from tssw.cli import main; sys.exit(main())"
# A progress bar's line ("render [####....] 3/12 ..." or "render 12 done in 0.5s").
PROGRESS = re.compile(r"^\s*\w+ (\[[#.]*\]|\d+ done in |\d+ +[\d.-]+/s)")


def tssw_cmd(*args) -> list[str]:
    """The argv that runs ``tssw ARGS`` in this interpreter with this checkout."""
    return [sys.executable, "-c", ENTRY, *map(str, args)]


def env(**extra) -> dict:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e.update({k: str(v) for k, v in extra.items()})
    return e


def run_tssw(*args, timeout=120, **extra) -> subprocess.CompletedProcess:
    """Run ``tssw ARGS`` to completion; text output captured."""
    return subprocess.run(
        tssw_cmd(*args), capture_output=True, text=True, timeout=timeout, env=env(**extra)
    )


def snapshot(folder) -> dict:
    """{relative path: sha1} of every file under ``folder``."""
    folder = pathlib.Path(folder)
    return {
        str(p.relative_to(folder)): hashlib.sha1(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def one_line(text: str) -> str:
    """The stderr of a failed command must be one line (progress lines aside), no traceback."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not PROGRESS.match(ln)]
    assert "Traceback" not in text, text
    assert len(lines) == 1, text
    return lines[0]


def can_mount() -> bool:
    """Whether a private tmpfs can be mounted (user namespaces: ``unshare -r -m``)."""
    if shutil.which("unshare") is None:
        return False
    res = subprocess.run(
        ["unshare", "-r", "-m", "sh", "-c", "mount -t tmpfs -o size=16k tmpfs /mnt"],
        capture_output=True,
    )
    return res.returncode == 0


def run_in_tmpfs(mountpoint, options: str, *args, **extra) -> subprocess.CompletedProcess:
    """Run ``tssw ARGS`` with a fresh tmpfs (``options``, e.g. ``size=64k`` or ``ro``) at
    ``mountpoint``, private to the process; stdout ends with the listing of the mount after
    the command (a line ``LISTING:`` then one name per line)."""
    cmd = shlex.join(tssw_cmd(*args))
    mp = shlex.quote(str(mountpoint))
    script = (
        f"mount -t tmpfs -o {options} tmpfs {mp} || exit 99; {cmd}; rc=$?; "
        f"echo LISTING:; ls -A {mp}; exit $rc"
    )
    return subprocess.run(
        ["unshare", "-r", "-m", "sh", "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        env=env(**extra),
    )
