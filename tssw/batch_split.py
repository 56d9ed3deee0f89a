"""Batch jobs of long clips split at shot cuts: chunk jobs out, one joined output back.

:func:`run_split` replaces each long job by chunk jobs (frame ranges starting at cuts, see
:mod:`tssw.chunks`) written to a hidden folder beside the output, runs everything on the
executor, then joins each clip's chunks into its output and reports one entry per clip.
The clip's landmarks are tracked (and cached) before its chunks start, so the workers do
not each track the whole clip. The chunk folder is removed whatever happens.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import time
import uuid

from tssw.errors import TsswError


@dataclasses.dataclass
class _Parent:
    job: object
    subs: list
    folder: str
    pieces: list
    cuts: int
    info: object
    t0: float
    prepare_seconds: float  # landmarks made sure of and cuts found, before the chunks


def _landmarks(job, info, cancel):
    from tssw.batch import _track_landmarks
    from tssw.landmarks import cache
    from tssw.pipeline import clip_landmarks

    if job.landmarks is not None:
        return job.landmarks
    if job.track is not None:
        return _track_landmarks(job.input, job.track, None, cancel)
    # Already cached (tssw.landmarks.cache): no need to read it here.
    if not cache.entry_path(cache.source_key(job.input), info.frame_count).is_file():
        clip_landmarks(job.input, cancel=cancel)  # tracked once: every chunk finds it
    return None


def _split(job, parts, min_chunk, cancel, executor):
    """(pieces, number of cuts, video info, landmarks) of a job, or None to run it whole."""
    from tssw.chunks import clip_cuts, plan_chunks
    from tssw.pipeline import parse_range
    from tssw.video import open_video

    with open_video(job.input) as reader:
        info = reader.info
    a, b = parse_range(job.frame_range, info.frame_count)
    if b - a < 2 * min_chunk:
        return None
    landmarks = _landmarks(job, info, cancel)
    # the cut search decodes the clip once, in ``parts`` stretches on the workers (cached)
    cuts = [c for c in clip_cuts(job.input, parts, cancel, executor.map) if a < c < b]
    pieces = plan_chunks(cuts, a, b, parts, min_chunk)
    return (pieces, len(cuts), info, landmarks) if len(pieces) > 1 else None


def run_split(jobs, executor, overwrite, on_event, cancel, parts, min_chunk) -> list[dict]:
    """Run ``jobs`` on ``executor`` with the long ones split; entries in ``jobs`` order."""
    from tssw.batch import BatchError

    run, parents = [], {}
    next_index = max((j.index for j in jobs), default=0) + 1
    for job in jobs:
        plan = None
        t_prepare = time.perf_counter()
        if overwrite or not os.path.exists(job.output):
            try:
                plan = _split(job, parts, min_chunk, cancel, executor)
            except (TsswError, ValueError, OSError):
                plan = None  # the clip's own task reports the problem
        if plan is None:
            run.append(job)
            continue
        prepared = time.perf_counter() - t_prepare
        pieces, cuts, info, landmarks = plan
        stem = os.path.splitext(os.path.basename(job.output))[0]
        folder = os.path.join(os.path.dirname(job.output),
                              f".tssw-chunks-{stem}-{uuid.uuid4().hex[:8]}")  # fmt: skip
        subs = []
        for k, (s, e) in enumerate(pieces):
            sub = dataclasses.replace(job, index=next_index, frame_range=f"{s}:{e}",
                                      output=os.path.join(folder, f"chunk-{k:03d}.mp4"),
                                      landmarks=landmarks)  # fmt: skip
            next_index += 1
            subs.append(sub)
        run.extend(subs)
        parents[job.index] = _Parent(job, subs, folder, pieces, cuts, info, t_prepare, prepared)
    if not parents and not run:
        raise BatchError("nothing to render")
    owner = {sub.index: p for p, par in parents.items() for sub in par.subs}
    done: dict[int, int] = {}

    def relay(ev):
        kind, i, a, _ = ev
        if i not in owner:
            return on_event(ev)
        p = parents[owner[i]]
        if kind == "start" and not any(s.index in done for s in p.subs):
            done[i] = 0
            on_event(("start", p.job.index, None, None))
        elif kind == "frames":
            done[i] = a
            total = sum(e - s for s, e in p.pieces)
            on_event(("frames", p.job.index, sum(done.get(s.index, 0) for s in p.subs), total))
        return None

    try:
        results = executor.run(run, overwrite, relay, cancel)
        by_index = {j.index: e for j, e in zip(run, results, strict=True)}
        entries = []
        for job in jobs:
            if job.index in parents:
                entry = _join(parents[job.index], by_index, cancel)
                on_event(("end", job.index, entry, None))
            else:
                entry = by_index[job.index]
            entries.append(entry)
        return entries
    finally:
        for p in parents.values():
            shutil.rmtree(p.folder, ignore_errors=True)


def _join(p: _Parent, by_index: dict, cancel) -> dict:
    from tssw.batch import _one_line, _stub
    from tssw.chunks import join
    from tssw.video import open_video

    parts = [by_index[s.index] for s in p.subs]
    workers = sorted({e["worker"] for e in parts if e.get("worker")})
    for status in ("failed", "cancelled"):
        bad = [(k, e) for k, e in enumerate(parts) if e["status"] == status]
        if bad:
            k, e = bad[0]
            s, t = p.pieces[k]
            entry = _stub(p.job, status, f"chunk {k + 1} (frames {s}:{t}): {e['reason']}")
            entry["worker"] = ", ".join(workers)
            return entry
    entry = _stub(p.job, "failed", "", ", ".join(workers))
    try:
        with open_video(p.job.input) as reader:
            ts = reader.timestamps()
        a, b = p.pieces[0][0], p.pieces[-1][1]
        t1 = float(ts[b - 1]) + 1.0 / float(p.info.fps)
        t_join = time.perf_counter()
        join([e["output"] for e in parts], p.job.output, source=p.job.input, fps=p.info.fps,
             t0=float(ts[a]), t1=t1, has_audio=p.info.has_audio)  # fmt: skip
        t_join = time.perf_counter() - t_join
    except (TsswError, ValueError, OSError) as exc:
        entry["reason"] = f"joining the chunks failed: {_one_line(exc)}"
        return entry
    seconds = time.perf_counter() - p.t0
    frames = sum(e["frames"] for e in parts)
    entry.update(status="done", frames=frames, faces=sum(e["faces"] for e in parts),
                 seconds=round(seconds, 3), fps=round(frames / max(seconds, 1e-9), 2),
                 chunks=len(parts), cuts=p.cuts, prepare_seconds=round(p.prepare_seconds, 3),
                 chunk_seconds=[e["seconds"] for e in parts],
                 join_seconds=round(t_join, 3))  # fmt: skip
    return entry
