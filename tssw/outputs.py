"""The one way to write an output file: checked up front, written under a temporary name.

Every command that writes (``render``, ``landmarks``, ``bench``, the editor's export) goes
through :func:`check_output` before any work and through :func:`atomic_output` (or
:func:`temp_path` / :func:`commit` / :func:`discard` for the video writer) to write:

* the output is never one of the inputs: not the input file, not any frame of an input
  image sequence or folder, not a makeup template or replacement source (same file by
  path, symlink or hard link);
* an existing file is replaced only with ``overwrite=True`` (``--overwrite`` / ``-y``);
* the extension fits the kind (``video``: .mp4 .m4v .mov; ``landmarks``: .json .csv;
  ``json``: .json);
* the folder exists or is created, is writable, the name is not empty, not a folder and
  not longer than the file system allows;
* the bytes go to ``.tssw-<host>-<pid>-<random>.<name>.part`` in the same folder, renamed
  over the output when complete and deleted on any exception, Ctrl-C or SIGTERM (the CLI
  turns SIGTERM into :class:`Terminated`, a KeyboardInterrupt: :func:`handle_signals`). A process killed outright
  (kill -9, power loss) leaves its ``.part``; the next check in that folder deletes the
  ones whose process is gone.

Errors are :class:`tssw.errors.OutputError` with a one-line message.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import signal
import socket
import time
import uuid

from tssw.errors import OutputError

#: Extensions accepted per output kind.
KINDS = {
    "video": (".mp4", ".m4v", ".mov"),
    "landmarks": (".json", ".csv"),
    "json": (".json",),
}
_HOST = hashlib.sha1(socket.gethostname().encode()).hexdigest()[:6]
_TEMP = re.compile(r"^\.tssw-([0-9a-f]{6})-(\d+)-[0-9a-f]{8}\..*\.part$")
# Names the writers of earlier versions used: ".<name>.<8 hex>.part" and ".tmp-XXXXXXXX<name>".
_LEGACY = re.compile(r"^\..+\.[0-9a-f]{8}\.part$")
_LEGACY_AGE = 3600.0  # seconds without a write before an old-style temporary is stale
_PATTERN = re.compile(r"%(0?\d*)d")  # as tssw.video.images reads a sequence
_live: set[str] = set()  # temporaries of this process, removed by discard_all()


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: unwinds like Ctrl-C (temporaries removed), exit code 143."""


_signals: list[int] = []  # signals received since handle_signals()


def handle_signals() -> dict:
    """Install the CLI's handlers in the main thread: SIGTERM raises :class:`Terminated`,
    SIGINT raises KeyboardInterrupt as usual; both are remembered (:func:`signalled`), so
    an error that a signal caused inside a library (FFmpeg's "immediate exit requested")
    still counts as a cancel. Returns the previous handlers, for :func:`restore_signals`.
    """
    _signals.clear()

    def on_term(signum, frame):
        _signals.append(signum)
        raise Terminated()

    def on_int(signum, frame):
        _signals.append(signum)
        raise KeyboardInterrupt()

    previous = {}
    try:
        previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, on_term)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not if ignored
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, on_int)
    except ValueError:  # not the main thread: leave the defaults
        pass
    return previous


def restore_signals(previous: dict) -> None:
    """Put back the handlers :func:`handle_signals` replaced."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)


def signalled() -> int | None:
    """The first SIGINT/SIGTERM received since :func:`handle_signals`, or None."""
    return _signals[0] if _signals else None


def input_files(spec) -> list[str]:
    """The files an input names: the file itself, or every frame of an image sequence.

    ``spec`` is a path as given to :func:`tssw.video.open_video`: a file, a folder of
    images or a printf pattern such as ``img_%04d.png`` (every file the pattern matches,
    not only the consecutive run the reader uses). A missing path gives ``[]``.
    """
    p = os.fspath(spec)
    if os.path.isfile(p):
        return [p]
    if os.path.isdir(p):  # every file: a folder input is read as its images
        return [e.path for e in os.scandir(p) if e.is_file()]
    m = _PATTERN.search(os.path.basename(p))
    if m is None:
        return []
    folder, name = os.path.split(p)
    regex = re.compile(re.escape(name[: m.start()]) + r"\d+" + re.escape(name[m.end() :]))
    try:
        names = os.listdir(folder or ".")
    except OSError:
        return []
    return [os.path.join(folder, n) for n in names if regex.fullmatch(n)]


def _same(a: str, b: str) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _name_max(folder: str) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def check_output(path, kind: str, *, inputs=(), overwrite: bool = False) -> str:
    """Check that ``path`` may be written as a ``kind`` output; create its folder.

    Parameters
    ----------
    path : str or os.PathLike
        The output the user named.
    kind : str
        A key of :data:`KINDS`.
    inputs : iterable of str
        Inputs (files, image folders or patterns) the output must not be.
    overwrite : bool
        Replace an existing file (otherwise refused).

    Returns
    -------
    str
        The absolute output path.

    Raises
    ------
    OutputError
        With a one-line message naming the problem.
    """
    text = "" if path is None else os.fspath(path)
    if not str(text).strip():
        raise OutputError("the output file name is empty")
    out = os.path.abspath(text)
    name = os.path.basename(out)
    if os.path.isdir(out) or text.endswith(os.sep):
        raise OutputError(f"{text}: is a folder; give a file name")
    for spec in inputs:
        if spec is None:
            continue
        spec = os.fspath(spec)
        for f in input_files(spec) or [spec]:
            if _same(out, f):
                what = "the input" if f == spec else f"a frame of the input {spec}"
                raise OutputError(f"{text}: the output would overwrite {what}")
    exts = KINDS[kind]
    if not name.lower().endswith(exts):
        raise OutputError(f"{text}: a {kind} output must end in {' or '.join(exts)}")
    folder = os.path.dirname(out)
    if len(name.encode()) > _name_max(folder if os.path.isdir(folder) else "/"):
        raise OutputError(
            f"{name[:40]}...: file name too long ({len(name.encode())} bytes; "
            f"the limit is {_name_max(folder if os.path.isdir(folder) else '/')})"
        )
    try:
        os.makedirs(folder, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(
            f"{folder}: cannot create the output folder (a file is in the way)"
        ) from None
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the output folder ({exc.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise OutputError(f"{folder}: output folder is not writable")
    if os.path.lexists(out) and not overwrite:
        raise OutputError(f"{text} exists; add --overwrite (-y) to replace it")
    clean_stale(folder)
    return out


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by someone else
    return True


def clean_stale(folder: str) -> list[str]:
    """Delete this tool's temporaries in ``folder`` whose writer is gone; return them.

    A temporary of this host is stale when its process no longer runs; one of another
    host (a shared folder) or an old-style name when it has not been written for an hour.
    """
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    now = time.time()
    for n in names:
        if not n.endswith(".part"):
            continue
        full = os.path.join(folder, n)
        m = _TEMP.match(n)
        if m and m.group(1) == _HOST:
            stale = not _pid_alive(int(m.group(2))) and full not in _live
        elif m or _LEGACY.match(n):
            try:
                stale = now - os.path.getmtime(full) > _LEGACY_AGE
            except OSError:
                continue
        else:
            continue
        if stale:
            with contextlib.suppress(OSError):
                os.remove(full)
                removed.append(full)
    return removed


def temp_path(out: str) -> str:
    """A fresh temporary name next to ``out`` (registered for :func:`discard_all`)."""
    folder, name = os.path.split(os.path.abspath(out))
    head = f".tssw-{_HOST}-{os.getpid()}-{uuid.uuid4().hex[:8]}."
    room = max(_name_max(folder) - len(head) - len(".part"), 1)
    name = name.encode()[:room].decode(errors="ignore")
    tmp = os.path.join(folder, f"{head}{name}.part")
    _live.add(tmp)
    return tmp


def discard(tmp: str) -> None:
    """Delete a temporary (if it exists) and forget it."""
    _live.discard(tmp)
    with contextlib.suppress(FileNotFoundError):
        os.remove(tmp)


def discard_all() -> None:
    """Delete every temporary this process still has (the CLI's last resort at exit)."""
    for tmp in list(_live):
        with contextlib.suppress(OSError):
            discard(tmp)


def commit(tmp: str, out: str) -> None:
    """Give the temporary the usual file mode and rename it over ``out``."""
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):
        os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, out)
    _live.discard(tmp)


def describe_os_error(exc: OSError, path=None) -> str:
    """One line for a write failure (disk full, name too long, read-only, quota)."""
    where = path or exc.filename or ""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"{where}: no space left on the device; nothing was written"
    if exc.errno == errno.ENAMETOOLONG:
        return f"{os.path.basename(str(where))[:40]}...: file name too long"
    return f"{where}: {exc.strerror or exc}"


@contextlib.contextmanager
def atomic_output(path, kind: str, *, inputs=(), overwrite: bool = False, checked=False):
    """Check ``path`` (unless ``checked``), yield a temporary path to write, rename it.

    On any exception (Ctrl-C and SIGTERM included) the temporary is deleted and the
    output is untouched; an ``OSError`` while writing (disk full...) becomes OutputError.
    """
    out = (
        os.path.abspath(os.fspath(path))
        if checked
        else check_output(path, kind, inputs=inputs, overwrite=overwrite)
    )
    tmp = temp_path(out)
    try:
        yield tmp
        commit(tmp, out)
    except OSError as exc:
        discard(tmp)
        raise OutputError(describe_os_error(exc, path)) from None
    except BaseException:
        discard(tmp)
        raise


def write_text(path, text: str, kind: str = "json", **kw) -> str:
    """Write ``text`` (UTF-8) through :func:`atomic_output`; return the absolute path."""
    with atomic_output(path, kind, **kw) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
    return os.path.abspath(os.fspath(path))
