"""Batch rendering: many clips with one look, on a local process pool or a Dask cluster.

A batch is a list of :class:`Job` (one input clip, one output file, the look as a preset
document, per-clip overrides) built by :func:`plan` from files, folders, globs and CSV/JSON
job lists. :func:`run_batch` renders them with an executor (:class:`LocalPool`, a process
per core, or :class:`DaskExecutor`, one ``Client.submit`` task per clip on an existing
``dask.distributed`` cluster), records per clip ``status`` (``done``, ``skipped``,
``failed``, ``cancelled``), frames, faces edited, seconds, fps and the one-line reason, and
writes ``OUTDIR/batch-report.json``. Each clip goes through :func:`tssw.pipeline.render`
(landmarks cached per clip, output written under a temporary name and renamed when
complete), so a stopped batch leaves no partial file and a rerun skips the finished clips.

Workers of a Dask cluster need only this package installed and the paths reachable under
the same names (shared storage); paths are checked on the worker and a clip the worker
cannot see fails with a message that names the worker.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import glob
import inspect
import json
import os
import socket
import threading
import time
import uuid

from tssw import presets
from tssw.errors import Cancelled, TsswError

VIDEO_EXTS = (".mp4", ".mov", ".m4v", ".mkv", ".avi", ".mpg", ".mpeg", ".webm", ".mxf", ".ts")
DEFAULT_TEMPLATE = "{stem}_{mode}.mp4"
REPORT_NAME = "batch-report.json"
JOB_KEYS = {"input", "output", "preset", "mode", "method", "alpha", "beta", "range",
            "track", "landmarks", "crf", "params"}  # fmt: skip
PARAM_KEYS = {
    "c", "neutral", "strength", "sex", "k", "sigma", "training_set", "template", "detail",
    "colour", "smooth", "source", "offset", "inset", "gain_smoothing",
}  # fmt: skip


class BatchError(TsswError):
    """A batch cannot be planned or run (bad inputs, job list, template or cluster)."""


@dataclasses.dataclass(frozen=True)
class Job:
    """One clip of a batch.

    look : a preset document (:func:`tssw.presets.to_dict`), already validated.
    frame_range : "A:B" or None; track : face track K (None: the largest face);
    landmarks : a landmarks JSON of the input or None (track, cached).
    prepared : a chunk of a split clip: the parent's prepared track of the whole clip
    (:mod:`tssw.batch_prepared`), used instead of loading and smoothing it again.
    """

    index: int
    input: str
    output: str
    look: dict
    frame_range: str | None = None
    track: int | None = None
    landmarks: str | None = None
    crf: int = 18
    prepared: str | None = None

    @property
    def mode(self) -> str:
        return self.look["mode"]


# ---- planning ------------------------------------------------------------------------
def _videos_in(folder: str) -> list[str]:
    names = sorted(os.listdir(folder))
    return [os.path.join(folder, n) for n in names
            if n.lower().endswith(VIDEO_EXTS) and not n.startswith(".")
            and os.path.isfile(os.path.join(folder, n))]  # fmt: skip


def _expand(item: str) -> list[tuple[str, dict, str]]:
    """(clip path, overrides, where) for one INPUTS item."""
    if any(ch in item for ch in "*?["):
        found = sorted(p for p in glob.glob(os.path.expanduser(item), recursive=True)
                       if os.path.isfile(p) and p.lower().endswith(VIDEO_EXTS))  # fmt: skip
        if not found:
            raise BatchError(f"{item}: the pattern matches no video")
        return [(p, {}, p) for p in found]
    path = os.path.expanduser(item)
    if os.path.isdir(path):
        found = _videos_in(path)
        if not found:
            raise BatchError(f"{item}: the folder holds no video ({', '.join(VIDEO_EXTS)})")
        return [(p, {}, p) for p in found]
    if not os.path.isfile(path):
        raise BatchError(f"{item}: no such file or folder")
    low = path.lower()
    if low.endswith(".csv"):
        return _read_csv(path)
    if low.endswith(".json"):
        return _read_json(path)
    return [(path, {}, path)]


def _read_csv(path: str) -> list[tuple[str, dict, str]]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise BatchError(f"{path}: cannot read the job list ({exc})") from None
    out = []
    for n, row in enumerate(rows, start=2):
        where = f"{path}:{n}"
        if None in row:
            raise BatchError(f"{where}: more cells than the header has columns")
        fields = {k.strip(): v.strip() for k, v in row.items() if v is not None and v.strip()}
        out.append(_job_entry(fields, os.path.dirname(os.path.abspath(path)), where))
    if not out:
        raise BatchError(f"{path}: the job list has no rows")
    return out


def _read_json(path: str) -> list[tuple[str, dict, str]]:
    try:
        if os.path.getsize(path) > 16 * 1024 * 1024:
            raise BatchError(f"{path}: too large for a job list (16 MiB max)")
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BatchError(f"{path}: cannot read the job list ({exc})") from None
    if isinstance(data, dict) and isinstance(data.get("jobs"), list):
        data = data["jobs"]
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
        raise BatchError(f'{path}: a JSON job list is a list of objects (or {{"jobs": [...]}})')
    if not data:
        raise BatchError(f"{path}: the job list has no jobs")
    base = os.path.dirname(os.path.abspath(path))
    return [_job_entry(d, base, f"{path}: job {i + 1}") for i, d in enumerate(data)]


def _job_entry(fields: dict, base: str, where: str) -> tuple[str, dict, str]:
    unknown = sorted(set(fields) - JOB_KEYS - PARAM_KEYS)
    if unknown:
        raise BatchError(f"{where}: unknown column or key {', '.join(unknown)}")
    if not fields.get("input"):
        raise BatchError(f"{where}: no input clip")
    over = dict(fields)
    params = over.pop("params", None) or {}
    if not isinstance(params, dict):
        raise BatchError(f"{where}: params must be an object")
    params = dict(params)
    params.update({k: over.pop(k) for k in list(over) if k in PARAM_KEYS})

    def rel(v):
        v = os.path.expanduser(str(v))
        return v if os.path.isabs(v) else os.path.normpath(os.path.join(base, v))

    for key in presets.PATH_PARAMS:
        if isinstance(params.get(key), str):
            params[key] = rel(params[key])
    for key in ("landmarks", "preset"):
        if over.get(key):
            over[key] = rel(over[key])
    if params:
        over["params"] = params
    return rel(over.pop("input")), over, where


def _number(v, kind, name, where):
    try:
        return kind(v)
    except (TypeError, ValueError):
        raise BatchError(f"{where}: {name} must be a number, got {v!r}") from None


def _job_look(look: presets.Preset, over: dict, where: str) -> dict:
    base = presets.load(over["preset"]) if over.get("preset") else look
    doc = presets.to_dict(base)
    mode = over.get("mode") or doc["mode"]
    params = dict(doc.get("params", {})) if mode == doc["mode"] else {}
    params.update(over.get("params", {}))
    doc.update(mode=mode, params=params)
    for key in ("alpha", "beta"):
        if over.get(key) not in (None, ""):
            doc[key] = _number(over[key], float, key, where)
    if over.get("method"):
        doc["method"] = over["method"]
    try:
        return presets.to_dict(presets.from_dict(doc, source=where))
    except presets.PresetError as exc:
        raise BatchError(str(exc)) from None


def plan(
    inputs,
    outdir,
    look: presets.Preset,
    *,
    template: str = DEFAULT_TEMPLATE,
    frame_range: str | None = None,
    crf: int = 18,
) -> list[Job]:
    """The jobs of ``inputs`` (files, folders, globs, CSV/JSON job lists) with ``look``.

    Paths become absolute (a cluster's workers must see them under the same names).
    Raises BatchError (one line) for a missing input, a bad job list row, an unknown
    template field or two clips that would write the same output.
    """
    if not inputs:
        raise BatchError("no inputs given")
    outdir = os.path.abspath(os.path.expanduser(str(outdir)))
    entries = [e for item in inputs for e in _expand(str(item))]
    jobs, seen = [], {}
    for i, (path, over, where) in enumerate(entries):
        path = os.path.abspath(path)
        job_look = _job_look(look, over, where)
        stem = os.path.splitext(os.path.basename(path))[0]
        fields = {"stem": stem, "mode": job_look["mode"], "index": i + 1,
                  "name": job_look.get("name") or job_look["mode"],
                  "parent": os.path.basename(os.path.dirname(path))}  # fmt: skip
        try:
            name = over.get("output") or template.format(**fields)
        except (KeyError, IndexError, ValueError) as exc:
            raise BatchError(
                f"output template {template!r}: unknown field {exc} (fields: {', '.join(fields)})"
            ) from None
        if not name.lower().endswith((".mp4", ".m4v", ".mov")):
            raise BatchError(f"{where}: output {name!r} must end in .mp4")
        out = os.path.normpath(os.path.join(outdir, os.path.expanduser(name)))
        if out in seen:
            raise BatchError(f"{where} and {seen[out]} would both write {out}")
        seen[out] = where
        rng = over.get("range") or frame_range
        track = over.get("track")
        jobs.append(Job(
            index=i, input=path, output=out, look=job_look, frame_range=rng,
            track=None if track in (None, "") else _number(track, int, "track", where),
            landmarks=over.get("landmarks"),
            crf=_number(over.get("crf", crf), int, "crf", where),
        ))  # fmt: skip
    return jobs


# ---- one clip (runs in a worker) -------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if isinstance(exc, TsswError | ValueError | OSError) else (
        f"{type(exc).__name__}: {text}")  # fmt: skip


def _track_landmarks(path: str, track: int, progress, cancel) -> str:
    """A landmarks file of face track ``track`` of ``path`` (cached beside the default)."""
    from tssw.landmarks import cache, io
    from tssw.landmarks.pipeline import track_video
    from tssw.video import open_video

    with open_video(path) as reader:
        n = reader.info.frame_count
    cached = cache.entry_path(cache.source_key(path), n).with_suffix(f".track{track}.json")
    if not cached.is_file():
        seq = track_video(path, track=track, progress=progress, cancel=cancel)
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_name(f".{cached.name}.{uuid.uuid4().hex[:8]}")
        io.save_json(seq, str(tmp))
        os.replace(tmp, cached)
    return str(cached)


def check_paths(job: Job, worker: str) -> None:
    """Raise BatchError naming ``worker`` when it cannot read a file of ``job``."""
    params = job.look.get("params", {})
    needed = [("input", job.input), ("landmarks", job.landmarks)]
    needed += [("prepared track", job.prepared)]
    needed += [(k, params.get(k)) for k in presets.PATH_PARAMS]
    for what, path in needed:
        if path and not (os.path.isfile(path) and os.access(path, os.R_OK)):
            raise BatchError(f"worker {worker} cannot see the {what} file {path}")
    folder = os.path.dirname(job.output)
    probe = folder
    while probe and not os.path.isdir(probe):
        probe = os.path.dirname(probe)
    if not os.access(probe or ".", os.W_OK):
        raise BatchError(f"worker {worker} cannot write the output folder {folder}")


def run_job(job: Job, *, overwrite=False, progress=None, cancel=None, worker=None) -> dict:
    """Render one job and return its report entry (never raises for a bad clip).

    ``progress(done, total)`` gets rendered frames; ``cancel.is_set()`` stops the clip (the
    entry says ``cancelled``, no output is left).
    """
    from tssw.pipeline import render, render_prepared

    worker = worker or f"{socket.gethostname()}:{os.getpid()}"
    entry = {"input": job.input, "output": job.output, "status": "failed", "frames": 0,
             "faces": 0, "seconds": 0.0, "fps": 0.0, "reason": "", "worker": worker}  # fmt: skip
    t0 = time.perf_counter()
    try:
        if cancel is not None and cancel.is_set():
            raise Cancelled("the batch was stopped before this clip started")
        check_paths(job, worker)
        if os.path.exists(job.output) and not overwrite:
            entry.update(status="skipped", reason="the output exists (use --overwrite)")
            return entry
        look = presets.from_dict(job.look, source=os.path.basename(job.input))
        kw = look.render_kwargs()
        if overwrite and "overwrite" in inspect.signature(render).parameters:
            kw["overwrite"] = True
        os.makedirs(os.path.dirname(job.output), exist_ok=True)
        if job.prepared is not None:  # a chunk: the parent prepared the whole track once
            # (and its audio is not written: the join carries the source's once)
            from tssw import batch_prepared

            clip, track, found = batch_prepared.load(job.prepared, job.input)
            stats = render_prepared(job.input, job.output, kw.pop("mode"), kw.pop("params"),
                                    clip=clip, track=track, found=found,
                                    frame_range=job.frame_range, progress=progress,
                                    cancel=cancel, crf=job.crf, audio=False,
                                    **kw)  # fmt: skip
        else:
            landmarks = job.landmarks
            if job.track is not None and landmarks is None:
                landmarks = _track_landmarks(job.input, job.track, None, cancel)
            stats = render(job.input, job.output, kw.pop("mode"), kw.pop("params"),
                           landmarks=landmarks, frame_range=job.frame_range, progress=progress,
                           cancel=cancel, crf=job.crf, **kw)  # fmt: skip
        entry.update(status="done", frames=int(stats["frames"]), faces=int(stats["faces"]),
                     render_fps=round(float(stats["fps"]), 2))  # fmt: skip
    except Cancelled as exc:
        entry.update(status="cancelled", reason=_one_line(exc))
    except Exception as exc:  # every failure of one clip is recorded, the batch goes on
        entry.update(status="failed", reason=_one_line(exc))
    entry["seconds"] = round(time.perf_counter() - t0, 3)
    if entry["frames"]:
        entry["fps"] = round(entry["frames"] / max(entry["seconds"], 1e-9), 2)
    return entry


def _stub(job: Job, status: str, reason: str, worker: str = "") -> dict:
    return {"input": job.input, "output": job.output, "status": status, "frames": 0,
            "faces": 0, "seconds": 0.0, "fps": 0.0, "reason": reason, "worker": worker}  # fmt: skip


def __getattr__(name):  # the executors live in tssw.batch_executors (imported when used)
    if name in ("LocalPool", "DaskExecutor", "executor_for", "warm_up"):
        from tssw import batch_executors

        return getattr(batch_executors, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ---- the batch -------------------------------------------------------------------------
def run_batch(
    jobs,
    outdir,
    executor,
    *,
    overwrite=False,
    on_event=None,
    cancel=None,
    split=None,
    min_chunk: int = 250,
    write: bool = True,
) -> dict:
    """Render ``jobs`` with ``executor``; write and return the report.

    ``on_event((kind, index, a, b))`` sees ``("start", i, None, None)``,
    ``("frames", i, done, total)`` and ``("end", i, entry, None)``. ``cancel.is_set()``
    stops the batch: running clips stop without leaving a file, queued ones are reported
    ``cancelled``; a rerun with the same outputs skips what is done. ``split`` (a number of
    parts, e.g. the workers) cuts clips of at least ``2 * min_chunk`` frames at shot cuts
    into chunks rendered in parallel and joined (:mod:`tssw.chunks`). ``write=False``
    returns the report without writing ``OUTDIR/batch-report.json``.
    """
    cancel = cancel or threading.Event()
    on_event = on_event or (lambda ev: None)
    started = time.time()
    t0 = time.perf_counter()
    jobs = list(jobs)
    if split and int(split) > 1:
        from tssw.batch_split import run_split

        entries = run_split(jobs, executor, overwrite, on_event, cancel, int(split), min_chunk)
    else:
        entries = executor.run(jobs, overwrite, on_event, cancel)
    summary = {s: sum(e["status"] == s for e in entries)
               for s in ("done", "skipped", "failed", "cancelled")}  # fmt: skip
    report = {
        "format": "tssw-batch-report",
        "version": 1,
        "started": datetime.datetime.fromtimestamp(started, datetime.UTC).isoformat(),
        "seconds": round(time.perf_counter() - t0, 3),
        "executor": executor.name,
        "summary": summary,
        "clips": entries,
    }
    if write:
        write_report(report, os.path.join(os.path.abspath(str(outdir)), REPORT_NAME))
    return report


def write_report(report: dict, path: str) -> None:
    """Write the report JSON atomically (:func:`tssw.outputs.write_text`)."""
    from tssw import outputs

    outputs.write_text(path, json.dumps(report, indent=1) + "\n", "json", overwrite=True)
