"""Long clips in parallel: split at shot cuts, render the chunks apart, join by remuxing.

A chunk is a frame range ``[s, e)`` that starts at a shot cut, so each chunk's render
starts its warper afresh (MBA) where the picture changes anyway and no temporal state has
to cross a join. The chunks are rendered as separate H.264 files (same encoder settings,
each opening with a keyframe); :func:`join` copies their video packets into one MP4, each
chunk shifted by its start time (no re-encoding, so no quality step at a join), and copies
the source's audio once over the whole range, exactly as a one-piece render does.

Cuts come from :func:`tssw.temporal.shots.detect_cuts` when that module is present, else
from a plain colour-histogram distance of consecutive thumbnails (:func:`histogram_cuts`).
"""

from __future__ import annotations

import os
import uuid
from fractions import Fraction

import av
import cv2
import numpy as np

from tssw.errors import Cancelled, VideoError

#: Bhattacharyya distance of consecutive HSV thumbnails above which a frame starts a shot.
CUT_DISTANCE = 0.35


def _hist(frame: np.ndarray) -> np.ndarray:
    small = cv2.resize(frame, (80, 60), interpolation=cv2.INTER_AREA)
    hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
    h = cv2.calcHist([hsv], [0, 1, 2], None, [16, 4, 4], [0, 180, 0, 256, 0, 256]).ravel()
    return h / max(float(h.sum()), 1.0)


def histogram_cuts(frames, threshold: float = CUT_DISTANCE) -> list[int]:
    """Indices (0-based within ``frames``) of frames that start a new shot.

    ``frames`` yields (H, W, 3) uint8 BGR images; a frame starts a shot when the
    Bhattacharyya distance of its 16x4x4 HSV histogram (an 80x60 thumbnail) to the previous
    frame's exceeds ``threshold``. Frame 0 is never a cut.
    """
    cuts, prev = [], None
    for i, frame in enumerate(frames):
        h = _hist(frame)
        if prev is not None and cv2.compareHist(prev, h, cv2.HISTCMP_BHATTACHARYYA) > threshold:
            cuts.append(i)
        prev = h
    return cuts


def find_cuts(path, a: int, b: int, cancel=None, index=None) -> list[int]:
    """Frame indices ``a < t < b`` of ``path`` where a new shot starts.

    ``index``: ``(identity, FrameIndex)`` of the file from the calling process
    (:func:`tssw.batch_prepared.known_index`), so a worker does not decode the whole
    stream to index it before decoding its stretch.
    """
    from tssw.video import open_video

    if index is not None:
        from tssw.video.probe import seed_index

        seed_index(str(path), *index)

    try:
        from tssw.temporal.shots import detect_cuts
    except ImportError:
        detect_cuts = histogram_cuts

    def frames(reader):
        for _, f in reader.frames(a, b):
            if cancel is not None and cancel.is_set():
                raise Cancelled("cancelled while looking for shot cuts")
            yield f

    with open_video(str(path)) as reader:
        return [a + i for i in detect_cuts(frames(reader)) if 0 < i < b - a]


def _cache_path(path, info):
    from tssw.landmarks import cache

    return cache.entry_path(cache.source_key(path), info.frame_count).with_suffix(".cuts.json")


def clip_cuts(path, segments=None, cancel=None, run=None) -> list[int]:
    """Every shot cut of ``path`` (frame indices), cached beside its landmarks.

    ``segments`` (default 1) searches that many stretches of the clip at once through
    ``run(fn, argument tuples) -> results`` (an executor's ``map``); each stretch starts one
    frame early so every pair of neighbouring frames is compared exactly once.
    """
    import json

    from tssw.video import open_video

    with open_video(str(path)) as reader:
        info = reader.info
    n = info.frame_count
    cached = _cache_path(path, info)
    try:
        return [int(c) for c in json.loads(cached.read_text())["cuts"]]
    except (OSError, ValueError, KeyError, TypeError):
        pass  # not cached yet (or damaged): search
    k = max(1, min(int(segments or 1), n // 100 or 1))
    edges = [round(n * i / k) for i in range(k + 1)]
    if run is None or k == 1:
        found = [find_cuts(str(path), 0, n, cancel=cancel)]
    else:
        from tssw.batch_prepared import known_index

        index = known_index(path)  # indexed here by open_video above
        items = [(str(path), max(0, s - 1), e, None, index)
                 for s, e in zip(edges[:-1], edges[1:], strict=True)]  # fmt: skip
        found = run(find_cuts, items)
    cuts = sorted({c for part in found for c in part})
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_name(f".{cached.name}.{uuid.uuid4().hex[:8]}")
        tmp.write_text(json.dumps({"cuts": cuts}))
        os.replace(tmp, cached)
    except OSError:
        pass  # a read-only cache only costs a new search next time
    return cuts


def plan_chunks(cuts, a: int, b: int, parts: int, min_frames: int = 250) -> list[tuple[int, int]]:
    """Split ``[a, b)`` at some of ``cuts`` into at most ``parts`` chunks of similar length.

    Each boundary is the cut nearest an even split point; chunks shorter than
    ``min_frames`` are not made (a clip without a usable cut stays one chunk).
    """
    cuts = sorted(c for c in set(int(c) for c in cuts) if a < c < b)
    parts = max(1, min(int(parts), (b - a) // max(1, min_frames)))
    bounds = [a]
    for k in range(1, parts):
        ideal = a + (b - a) * k / parts
        options = [c for c in cuts if c - bounds[-1] >= min_frames and b - c >= min_frames]
        if not options:
            break
        best = min(options, key=lambda c: abs(c - ideal))
        if best > bounds[-1]:
            bounds.append(best)
    bounds.append(b)
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def audio_track(source, path, t0: float, t1: float, cancel=None) -> str:
    """Write ``source``'s audio over ``[t0, t1)`` seconds to ``path`` (an audio-only MP4),
    exactly as a one-piece render carries it (copied, or re-encoded to AAC); run beside
    the chunk renders so the join only copies its packets."""
    from tssw import outputs
    from tssw.video.audio import AudioCarrier

    tmp = outputs.temp_path(os.path.abspath(str(path)))
    try:
        with av.open(tmp, "w", format="mp4") as out:
            carrier = AudioCarrier(out, str(source), t0, t1)
            try:
                t = 0.0
                while t < t1 - t0:
                    if cancel is not None and cancel.is_set():
                        raise Cancelled("cancelled while carrying the audio")
                    t += 2.0
                    carrier.pump(t)
                carrier.finish()
            finally:
                carrier.close()
        os.replace(tmp, path)
    except BaseException:
        outputs.discard(tmp)
        raise
    return str(path)


class _TrackCopy:
    """The packets of an audio-only file (:func:`audio_track`) muxed as they are, with
    AudioCarrier's ``pump(until)`` / ``finish()`` so the output stays interleaved."""

    def __init__(self, out, path):
        self._in = av.open(str(path))
        stream = self._in.streams.audio[0]
        self._out, self._container, self._tb = (
            out.add_stream_from_template(stream),
            out,
            stream.time_base,
        )
        self._packets = (p for p in self._in.demux(stream) if p.size)
        self._next = next(self._packets, None)

    def pump(self, until: float) -> None:
        while self._next is not None and (self._next.pts is None
                                          or float(self._next.pts * self._tb) < until):  # fmt: skip
            self._next.stream = self._out
            self._container.mux(self._next)
            self._next = next(self._packets, None)

    def finish(self) -> None:
        self.pump(float("inf"))
        self.close()

    def close(self) -> None:
        if self._in is not None:
            self._in.close()
            self._in = None


def join(chunks, output, *, source, fps, t0: float, t1: float, has_audio: bool,
         audio=None) -> None:  # fmt: skip
    """Concatenate the video of ``chunks`` (paths, in order, each starting at time 0) into
    ``output`` and carry ``source``'s audio over ``[t0, t1)`` seconds once (or copy the
    packets of ``audio``, that range already written by :func:`audio_track`).

    Chunk ``k`` is shifted by the frames of the chunks before it at ``fps``; the packets are
    copied, not re-encoded. The file is written under a temporary name and renamed; it
    raises VideoError (nothing left) if the chunks' encoders disagree.
    """
    from tssw import outputs
    from tssw.video.audio import AudioCarrier

    output = os.path.abspath(str(output))
    tmp = outputs.temp_path(output)
    fps = Fraction(fps)
    inputs = [av.open(str(p)) for p in chunks]
    out = carrier = None
    try:
        streams = [c.streams.video[0] for c in inputs]
        extradata = {bytes(s.codec_context.extradata or b"") for s in streams}
        if len(extradata) != 1:
            raise VideoError(f"{output}: the chunks' encoder headers differ; cannot join them")
        out = av.open(tmp, "w", format="mp4")
        vout = out.add_stream_from_template(streams[0])
        if audio is not None:
            carrier = _TrackCopy(out, audio)
        elif has_audio:
            carrier = AudioCarrier(out, str(source), t0, t1)
        start = 0  # frames before this chunk
        for container, stream in zip(inputs, streams, strict=True):
            tb = stream.time_base
            shift = Fraction(start) / fps / tb
            if shift.denominator != 1:
                shift = Fraction(round(shift))
            n = 0
            for packet in container.demux(stream):
                if packet.size == 0:
                    continue
                if packet.pts is not None:
                    packet.pts += int(shift)
                if packet.dts is not None:
                    packet.dts += int(shift)
                packet.stream = vout
                out.mux(packet)
                n += 1
                if carrier is not None and packet.pts is not None:
                    carrier.pump(float(packet.pts * tb) + 0.5)
            start += n
        if carrier is not None:
            carrier.finish()
        out.close()
        out = None
        outputs.commit(tmp, output)
    except BaseException:
        if out is not None:
            try:
                out.close()
            except (av.error.FFmpegError, OSError, ValueError):
                pass
        outputs.discard(tmp)
        raise
    finally:
        if carrier is not None:
            carrier.close()
        for c in inputs:
            c.close()
