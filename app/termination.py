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
import signal
import socket

SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGINT", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def ended_by_signals(app, window):
    """While the block runs (the event loop), a signal of :data:`SIGNALS` makes
    ``window.end_session(signum)`` run on the GUI thread; the previous handlers and wakeup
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
            window.end_session(numbers[0])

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
