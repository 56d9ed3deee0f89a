"""The export's render in its own process, so the editor's GUI thread never waits for it.

``tssw.pipeline.render`` runs three busy threads (decode, warp, encode) that hold the GIL
for tens of milliseconds at a time; in the editor's process that froze the GUI thread for
up to ~400 ms during an export (measured: a 5 ms sleep loop beside a 720p render). In a
spawned child the editor keeps its interpreter to itself, as Shotcut's exports run in a
separate melt process. :func:`run_export` is called on a worker thread of the editor: it
starts the child, relays its progress, passes a cancel on, and returns the render's stats
or raises its error (one line) or :class:`tssw.errors.Cancelled`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import time

from tssw.errors import Cancelled, TsswError


def _child(job: dict, messages, cancel, parent: int) -> None:
    """The child's body: ``render`` with the editor's landmark sequence and settings."""
    # Well below the editor: its 3 busy threads (and x264's) would otherwise take turns
    # with the GUI thread on the cores; the render-ahead thread sits at the same level.
    try:
        os.nice(10)
    except (AttributeError, OSError):
        pass
    from app.workers.engine import mode_kwargs, spec_sequence
    from tssw.outputs import handle_signals
    from tssw.pipeline import render

    handle_signals()  # a SIGTERM stops the render as a cancel does: no file left
    last = [0.0]

    def progress(done: int, total: int) -> None:
        if os.getppid() != parent:  # the editor died (kill -9): nobody waits for this file
            cancel.set()
        now = time.perf_counter()
        if done == total or now - last[0] >= 0.1:  # 10 messages a second at most
            last[0] = now
            messages.put(("progress", done, total))

    spec, info = job["spec"], job["info"]
    try:
        # The sequence itself, not a JSON file of it (rounded to 1/1000 px): the frames
        # written are the preview's and the render cache's, bit for bit.
        seq = spec_sequence(info, spec, identify=False)
        stats = render(
            info.path, job["out"], spec.mode, mode_kwargs(spec.mode, dict(spec.mode_params)),
            landmarks=seq, method=spec.method, alpha=spec.alpha, beta=spec.beta,
            frame_range=job["frame_range"], progress=progress, cancel=cancel,
            crf=job["crf"], output_size=job["output_size"],
            overwrite=True,  # the editor asked before replacing
            edit_weight=spec.edit_weight(info.frame_count),  # keyframed parameters
        )  # fmt: skip
        messages.put(("done", stats))
    except Cancelled as exc:
        messages.put(("cancelled", str(exc)))
    except KeyboardInterrupt:  # SIGTERM (tssw.outputs.Terminated) or Ctrl-C: file removed
        messages.put(("cancelled", "export stopped by a signal; nothing was written"))
    except (TsswError, ValueError, OSError) as exc:
        messages.put(("error", str(exc)))
    except Exception as exc:  # an unexpected failure still reaches the user as one line
        messages.put(("error", f"{type(exc).__name__}: {exc}"))


def run_export(job: dict, progress, cancel) -> dict:
    """Render ``job`` (``info``, ``spec``, ``out``, ``frame_range``, ``crf``,
    ``output_size``) in a child process; ``progress(done, total)`` is called on this
    thread; when ``cancel`` (an Event) is set the child stops and Cancelled is raised."""
    ctx = mp.get_context("spawn")  # no fork of a Qt process
    messages, child_cancel = ctx.Queue(), ctx.Event()
    proc = ctx.Process(target=_child, args=(job, messages, child_cancel, os.getpid()),
                       daemon=True, name="tssw-export")  # fmt: skip
    proc.start()
    try:
        while True:
            if cancel.is_set():
                child_cancel.set()
            try:
                item = messages.get(timeout=0.1)
            except queue.Empty:
                if not proc.is_alive() and messages.empty():
                    code = proc.exitcode
                    raise TsswError(f"the export stopped unexpectedly (exit {code})") from None
                continue
            kind = item[0]
            if kind == "progress":
                progress(item[1], item[2])
            elif kind == "done":
                return item[1]
            elif kind == "cancelled":
                raise Cancelled("export cancelled; nothing was written")
            else:
                raise TsswError(item[1])
    finally:
        proc.join(10)
        if proc.is_alive():
            proc.kill()
            proc.join()
        messages.close()
