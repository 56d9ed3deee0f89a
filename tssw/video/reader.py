"""Read a video file: streaming iteration and exact random access to frame ``i``.

Frame ``i`` is the ``i``-th frame the demux/decode loop of :mod:`tssw.video.probe` yields.
Random access seeks to the keyframe at or before frame ``i`` (by its pts from the index),
decodes forward and matches frames to indices by pts, so it returns exactly what
sequential decoding returns. A small LRU cache and a "decode forward when the target is
close ahead" rule keep scrubbing and frame stepping fast.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator

import numpy as np

from tssw.errors import VideoError
from tssw.video import codec_threads
from tssw.video.buffers import BIG_FRAME
from tssw.video.info import VideoInfo, probe
from tssw.video.probe import FrameIndex, build_index, decode_loop, open_container


def to_bgr(frame, rotation: int) -> np.ndarray:
    """Convert a PyAV frame to an upright (H, W, 3) uint8 BGR array (contiguous)."""
    img = frame.to_ndarray(format="bgr24", threads=codec_threads.scaler_threads())
    if rotation:
        img = np.ascontiguousarray(np.rot90(img, k=-(rotation // 90)))
    return img


class VideoReader:
    """A video file opened for reading; use :func:`tssw.video.open_video` to make one.

    Parameters
    ----------
    path : str
        Video file.
    cache_size : int
        Frames kept by :meth:`frame` (720p BGR is 2.7 MB each).
    """

    def __init__(self, path: str, cache_size: int = 16):
        self.path = str(path)
        self._index: FrameIndex = build_index(self.path)
        self.info: VideoInfo = probe(self.path)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._cache_size = max(1, int(cache_size))
        self._lock = threading.Lock()
        self._pts_to_index = {int(p): i for i, p in enumerate(self._index.pts)}
        # Random-access state: one container, decoder positioned after frame ``_cursor``.
        self._frames_iter = None
        self._cursor = -1
        self._seek_back = 1
        # The random-access container between seeks (a list: _seek_decoder hands it back).
        self._spare: list = []
        self._closed = False
        #: Counters for tests and benchmarks: seeks done and frames decoded by frame().
        self.stats = {"seeks": 0, "decoded": 0, "cache_hits": 0}

    # -- context manager -------------------------------------------------------------
    def __enter__(self) -> VideoReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the decoder; the reader cannot be used afterwards."""
        self._drop_decoder()
        while self._spare:
            self._spare.pop()[0].close()
        self._cache.clear()
        self._closed = True

    def __len__(self) -> int:
        return self.info.frame_count

    # -- sequential ------------------------------------------------------------------
    def __iter__(self) -> Iterator[np.ndarray]:
        """Yield every frame, (H, W, 3) uint8 BGR, with memory flat in video length."""
        for _, img in self.frames():
            yield img

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, frame)`` for ``start <= index < stop`` in order.

        Uses its own decoder, so it can run while :meth:`frame` is used elsewhere. Closing the
        generator stops decoding at once.
        """
        n = self.info.frame_count
        stop = n if stop is None else min(int(stop), n)
        start = max(0, int(start))
        if start >= stop:
            return
        rot = self._index.rotation
        # Frame threads hold a decoded frame each: 48 MB more at 4K than slice threads.
        big = self.info.width * self.info.height >= BIG_FRAME
        frames = self._seek_decoder(start, "SLICE" if big else "AUTO")
        try:
            for i, frame in frames:
                if i >= stop:
                    break
                if i >= start:
                    yield i, to_bgr(frame, rot)
        finally:
            frames.close()

    # -- random access ---------------------------------------------------------------
    def frame(self, i: int) -> np.ndarray:
        """Return frame ``i`` (a copy, (H, W, 3) uint8 BGR), identical to sequential decoding.

        Raises
        ------
        IndexError
            ``i`` outside ``[0, frame_count)`` (negative indices count from the end).
        """
        n = self.info.frame_count
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"frame {i} out of range: the video has {n} frames")
        if self._closed:
            raise VideoError(f"{self.path}: reader is closed")
        with self._lock:
            img = self._cache.get(i)
            if img is not None:
                self._cache.move_to_end(i)
                self.stats["cache_hits"] += 1
                return img.copy()
            img = self._decode_to(i)
            return img.copy()

    def keyframe_indices(self) -> np.ndarray:
        """Sorted (K,) int indices of the keyframes (random access decodes from these)."""
        return np.flatnonzero(self._index.keyframe)

    def timestamps(self) -> np.ndarray:
        """Return (N,) float64 presentation times in seconds, the first frame at 0."""
        idx = self._index
        rel = idx.pts - idx.pts[0]
        if not idx.seekable:
            return np.arange(len(rel), dtype=np.float64) / float(self.info.fps)
        return rel.astype(np.float64) * float(idx.time_base)

    def _remember(self, i: int, img: np.ndarray) -> None:
        self._cache[i] = img
        self._cache.move_to_end(i)
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)

    def _drop_decoder(self) -> None:
        if self._frames_iter is not None:
            self._frames_iter.close()  # closes its container
        self._frames_iter = None
        self._cursor = -1

    def _decode_to(self, i: int) -> np.ndarray:
        keys = self._index.keyframe
        # The keyframe that starts the GOP holding i: decoding forward from the current
        # position is cheaper than a seek whenever the cursor is already inside that GOP.
        key = int(np.flatnonzero(keys[: i + 1])[-1])
        # Decode forward when that is no more work than seeking: it is inside i's GOP or
        # fewer frames away than i is from its keyframe (stepping across a GOP boundary).
        ahead = (
            self._frames_iter is not None
            and self._cursor < i
            and (self._cursor >= key or i - self._cursor <= i - key + 2)
        )
        if not ahead:
            self._drop_decoder()
            self.stats["seeks"] += 1
            # Slice threads only: frame threads add a pipeline delay to every seek.
            self._frames_iter = self._seek_decoder(i, "SLICE", self._spare)
        rot = self._index.rotation
        keep_from = i - min(4, self._cache_size // 4)  # also cache a few frames before i
        for j, frame in self._frames_iter:
            self._cursor = j
            self.stats["decoded"] += 1
            if j == i:
                img = to_bgr(frame, rot)
                self._remember(j, img)
                return img
            if j >= keep_from and j not in self._cache:
                self._remember(j, to_bgr(frame, rot))
            if j > i:
                break
        self._drop_decoder()
        raise VideoError(f"{self.path}: frame {i} could not be decoded")

    def _seek_decoder(
        self, i: int, thread_type: str, keep: list | None = None
    ) -> Iterator[tuple[int, object]]:
        """Yield ``(index, frame)`` from a decoder started so that it reaches frame ``i``.

        Opens its own container (closed when the generator is closed). It seeks to the
        keyframe before ``i``; if the demuxer lands after frame ``i`` (MPEG program streams
        seek by byte estimates) it retries from ever earlier keyframes, and remembers how far
        back this file needs. From frame 0 it decodes from a fresh open, with no seek at all.
        """
        idx = self._index
        if not idx.seekable:
            # Timestamps cannot name frames: count them from the start, as the index did.
            container, stream = open_container(self.path)
            try:
                stream.thread_type = thread_type
                codec_threads.apply(stream.codec_context)
                yield from enumerate(decode_loop(container, stream))
            finally:
                container.close()
            return
        key_positions = np.flatnonzero(idx.keyframe[: i + 1])
        back = self._seek_back
        while True:
            back = min(back, len(key_positions))
            k = int(key_positions[max(0, len(key_positions) - back)])
            if k > 0 and keep:
                # Reuse the open container (seek flushes the decoder): saves the open and
                # decoder start-up, about 15 ms at 720p.
                container, stream = keep.pop()
            else:
                container, stream = open_container(self.path)
                stream.thread_type = thread_type
                codec_threads.apply(stream.codec_context)  # a batch worker's own count
            try:
                if k > 0:
                    container.seek(int(idx.pts[k]), stream=stream, backward=True)
                first = None
                for frame in decode_loop(container, stream):
                    j = self._pts_to_index.get(frame.pts) if frame.pts is not None else None
                    if j is None or (first is None and not idx.keyframe[j]):
                        # Before the first keyframe decoded: open-GOP leading frames whose
                        # references were skipped, so their pixels differ from sequential.
                        continue
                    if first is None:
                        first = j  # where the demuxer really landed
                        if j > i:
                            break  # landed too late: retry from an earlier keyframe
                    if j < first:
                        continue
                    yield j, frame
                else:
                    if first is not None or k == 0:
                        return
                    # nothing decodable after the seek point (landed at the end): go back
            finally:
                if keep is not None and not keep:
                    keep.append((container, stream))  # the caller closes it
                else:
                    container.close()
            if k == 0:
                return
            back *= 2
            self._seek_back = max(self._seek_back, back)
