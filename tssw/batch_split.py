"""Batch jobs of long clips split at shot cuts: chunk jobs out, one joined output back.

:func:`run_split` replaces each long job by chunk jobs (frame ranges starting at cuts, see
:mod:`tssw.chunks`) written to a hidden folder beside the output, runs everything on the
executor, then joins each clip's chunks into its output and reports one entry per clip.
The clip is prepared once before its chunks start (landmarks tracked or loaded, shot cuts
from the tracker's, the smoothed track and the frame index saved for the chunks:
:mod:`tssw.batch_prepared`), so no worker loads, smooths or decodes the whole clip again.
The chunk folder is removed whatever happens.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import threading
import time
import uuid

from tssw.errors import TsswError, VideoError


@dataclasses.dataclass
class _Parent:
    job: object
    subs: list
    folder: str
    pieces: list
    cuts: tuple  # (how many, "landmarks" (the tracker's) or "search")
    info: object
    t0: float
    prepare_seconds: float  # the clip prepared (landmarks, cuts, track), before the chunks
    audio: object = None  # _AudioTrack: the source's audio written beside the chunks


class _AudioTrack(threading.Thread):
    """The clip's audio range carried to ``folder/audio.mp4`` (:func:`tssw.chunks.audio_track`)
    while the chunks render, so an MP2 or PCM source is not re-encoded after them."""

    def __init__(self, p: _Parent, cancel):
        super().__init__(name="tssw-split-audio", daemon=True)
        self.source, self.range, self.cancel = p.job.input, _audio_range(p), cancel
        self.path = os.path.join(p.folder, "audio.mp4")
        self.error: BaseException | None = None

    def run(self) -> None:
        from tssw.chunks import audio_track

        try:
            audio_track(self.source, self.path, *self.range, cancel=self.cancel)
        except BaseException as exc:  # reported by the join
            self.error = exc


def _audio_range(p: _Parent) -> tuple[float, float]:
    """Seconds ``(t0, t1)`` of the split range on the source's video timeline."""
    from tssw.video import open_video

    with open_video(p.job.input) as reader:
        ts = reader.timestamps()
    a, b = p.pieces[0][0], p.pieces[-1][1]
    return float(ts[a]), float(ts[b - 1]) + 1.0 / float(p.info.fps)


def _landmarks(job, cancel):
    """The landmarks file argument of :func:`tssw.pipeline.clip_landmarks` for ``job``."""
    from tssw.batch import _track_landmarks

    if job.landmarks is None and job.track is not None:
        return _track_landmarks(job.input, job.track, None, cancel)
    return job.landmarks  # None: the cache (tracked here, once, when not cached yet)


def _split(job, parts, min_chunk, cancel, executor):
    """(pieces, (number of cuts, where from), video info, landmarks, prepared track file)
    of a job, or None to run it whole.

    The whole clip is prepared here once (landmarks, shot cuts, the smoothed track and the
    frame index: :mod:`tssw.batch_prepared`); its chunks only render their ranges.
    """
    from tssw import batch_prepared, presets
    from tssw.chunks import clip_cuts, plan_chunks
    from tssw.pipeline import DEFAULT_METHOD, clip_landmarks, parse_range, prepare_clip
    from tssw.video import open_video

    with open_video(job.input) as reader:
        info = reader.info
    a, b = parse_range(job.frame_range, info.frame_count)
    if b - a < 2 * min_chunk:
        return None
    landmarks = _landmarks(job, cancel)
    seq = clip_landmarks(job.input, landmarks=landmarks, cancel=cancel)
    # The tracker's own shot cuts (tssw.temporal.shots) when the landmarks have them; else
    # one search of the clip, in ``parts`` stretches on the workers (cached beside them).
    source = "landmarks" if seq.cuts else "search"
    cuts = list(seq.cuts) or clip_cuts(job.input, parts, cancel, executor.map)
    cuts = [c for c in cuts if a < c < b]
    pieces = plan_chunks(cuts, a, b, parts, min_chunk)
    if len(pieces) < 2:
        return None
    method = presets.from_dict(job.look).render_kwargs().get("method", DEFAULT_METHOD)
    clip, report = prepare_clip(seq, (info.height, info.width), float(info.fps), method)
    stem = os.path.splitext(os.path.basename(job.output))[0]
    folder = os.path.join(os.path.dirname(job.output),
                          f".tssw-chunks-{stem}-{uuid.uuid4().hex[:8]}")  # fmt: skip
    os.makedirs(folder)
    try:
        prepared = batch_prepared.save(os.path.join(folder, "track.npz"), job.input, clip,
                                       report, seq.found)  # fmt: skip
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return pieces, (len(cuts), source), info, landmarks, prepared


def run_split(jobs, executor, overwrite, on_event, cancel, parts, min_chunk) -> list[dict]:
    """Run ``jobs`` on ``executor`` with the long ones split; entries in ``jobs`` order."""
    from tssw.batch import BatchError

    run, parents = [], {}
    next_index = max((j.index for j in jobs), default=0) + 1
    try:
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
            pieces, cuts, info, landmarks, track = plan
            folder = os.path.dirname(track)
            subs = []
            for k, (s, e) in enumerate(pieces):
                sub = dataclasses.replace(job, index=next_index, frame_range=f"{s}:{e}",
                                          output=os.path.join(folder, f"chunk-{k:03d}.mp4"),
                                          landmarks=landmarks, prepared=track)  # fmt: skip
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
                on_event(("frames", p.job.index, sum(done.get(s.index, 0) for s in p.subs),
                          total))  # fmt: skip
            return None

        for p in parents.values():
            if p.info.has_audio:
                p.audio = _AudioTrack(p, cancel)
                p.audio.start()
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
            if p.audio is not None:
                p.audio.join()  # it writes in the folder: stopped (cancel) or done first
            shutil.rmtree(p.folder, ignore_errors=True)


def _join(p: _Parent, by_index: dict, cancel) -> dict:
    from tssw.batch import _one_line, _stub
    from tssw.chunks import join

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
        t0, t1 = _audio_range(p)
        t_join = time.perf_counter()
        audio = None
        if p.audio is not None:
            p.audio.join()
            if p.audio.error is not None:
                raise VideoError(f"carrying the audio: {_one_line(p.audio.error)}")
            audio = p.audio.path
        join([e["output"] for e in parts], p.job.output, source=p.job.input, fps=p.info.fps,
             t0=t0, t1=t1, has_audio=p.info.has_audio, audio=audio)  # fmt: skip
        t_join = time.perf_counter() - t_join
    except (TsswError, ValueError, OSError) as exc:
        entry["reason"] = f"joining the chunks failed: {_one_line(exc)}"
        return entry
    seconds = time.perf_counter() - p.t0
    frames = sum(e["frames"] for e in parts)
    entry.update(status="done", frames=frames, faces=sum(e["faces"] for e in parts),
                 seconds=round(seconds, 3), fps=round(frames / max(seconds, 1e-9), 2),
                 chunks=len(parts), cuts=p.cuts[0], cuts_from=p.cuts[1],
                 prepare_seconds=round(p.prepare_seconds, 3),
                 chunk_seconds=[e["seconds"] for e in parts],
                 join_seconds=round(t_join, 3))  # fmt: skip
    return entry
