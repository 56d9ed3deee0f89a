"""The editor's answer to SIGTERM, SIGINT and SIGHUP (a logout, ``kill``, Ctrl-C in its
terminal, the terminal closed): keep the unsaved work for recovery, stop the work, quit.

Without it such a signal ended the process at once: the last three seconds of edits (the
autosave waits for a pause) were lost, the lock file stayed behind, Python's resource
tracker warned of leaked semaphores, and a running export's child rendered on alone. Qt's
event loop runs in C++, so a Python signal handler would wait for the next Python call;
the signal's number is written to a socket (``signal.set_wakeup_fd``) that a
``QSocketNotifier`` watches, which wakes the loop at once. No question is asked: there may
be no one to answer it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import threading

#: After the signal the editor exits within this many seconds, whatever still runs.
END_WITHIN_S = 20.0
SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGINT", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def ended_by_signals(app, window):
    """While the block runs (the event loop), a signal of :data:`SIGNALS` makes
    :func:`end_session` run on the GUI thread; the previous handlers and wakeup
    descriptor are put back after it."""
    from PySide6.QtCore import QSocketNotifier

    reader, writer = socket.socketpair()
    reader.setblocking(False)
    writer.setblocking(False)
    try:
        previous_fd = signal.set_wakeup_fd(writer.fileno())
    except ValueError:  # not the main thread: leave signals as they are
        reader.close()
        writer.close()
        yield
        return
    previous = {s: signal.signal(s, lambda *_: None) for s in SIGNALS}

    def wake() -> None:
        try:
            got = reader.recv(64)
        except OSError:
            return
        numbers = [b for b in got if b in SIGNALS]
        if numbers:
            end_session(window, numbers[0])

    notifier = QSocketNotifier(reader.fileno(), QSocketNotifier.Type.Read, app)
    notifier.activated.connect(wake)
    try:
        yield
    finally:
        notifier.setEnabled(False)
        signal.set_wakeup_fd(previous_fd)
        for s, handler in previous.items():
            signal.signal(s, handler)
        reader.close()
        writer.close()


def end_session(window, signum: int) -> None:
    """Quit ``window``'s editor at once, asking nothing: unsaved changes are written to
    the recovery file now (the autosave timer waits for a pause) and kept for the next
    start; an export is cancelled, leaving no file. The event loop ends with
    ``128 + signum``, as a process killed by the signal would."""
    from PySide6.QtWidgets import QApplication

    if getattr(window, "_ending", False):
        return
    window._ending = True
    # a stop that hangs (a worker deaf to its cancel) must not keep a logout waiting
    guard = threading.Timer(END_WITHIN_S, os._exit, (128 + int(signum),))
    guard.daemon = True
    guard.start()
    window.playback.pause()
    window.autosave_now(background=False)
    window.stop_everything()
    if window.project.dirty and os.path.exists(window.autosaver.path):
        window.autosaver.release()  # the next start offers it
    else:
        window.autosaver.close()
    QApplication.instance().exit(128 + int(signum))
