"""Open a container safely and index its video frames by decoding (the true frame count).

Container headers are not trusted: MPEG program streams carry no frame count and MP4 files
cut short claim frames they no longer hold. The index is therefore built by running the
same demux/decode loop that sequential reading uses (:func:`decode_loop`), so index ``i``
always names the ``i``-th frame sequential decoding yields. Decoding without converting
pixels is cheap (a 720p H.264 clip indexes at several hundred fps) and the result is cached
per file identity ``(realpath, size, mtime_ns)``: :func:`cached_index` reads that cache,
:func:`seed_index` fills it with an index another process built (a split render's chunks
get the parent's), :func:`forget_index` empties it.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

import av
import numpy as np

from tssw.errors import VideoError

#: Demuxers that "succeed" on arbitrary bytes (ffmpeg shows text files as ANSI art).
_BOGUS_FORMATS = {"tty", "txt"}
#: Frame rates that real clips use; a computed rate this close to one is snapped to it.
_STANDARD_RATES = [
    Fraction(24000, 1001),
    Fraction(24),
    Fraction(25),
    Fraction(30000, 1001),
    Fraction(30),
    Fraction(48),
    Fraction(50),
    Fraction(60000, 1001),
    Fraction(60),
    Fraction(100),
    Fraction(120000, 1001),
    Fraction(120),
]


@dataclass(frozen=True)
class FrameIndex:
    """What decoding the whole video stream found.

    Attributes
    ----------
    pts : (N,) int64 array
        Presentation timestamp of each decoded frame in ``time_base`` units, in output order.
    keyframe : (N,) bool array
        Whether frame ``i`` is a keyframe (a seek target).
    time_base : Fraction
        Seconds per pts unit.
    rotation : int
        Clockwise degrees (0, 90, 180, 270) to turn the stored frames to show them upright,
        from the stream's display matrix (the ``rotate`` tag phones write).
    seekable : bool
        True when every frame has a distinct, increasing pts, so frames found after a seek
        can be matched to their index; otherwise random access decodes from the start.
    """

    pts: np.ndarray
    keyframe: np.ndarray
    time_base: Fraction
    rotation: int
    seekable: bool


_INDEX_CACHE: dict[tuple, FrameIndex] = {}
_CACHE_LOCK = threading.Lock()


def file_identity(path: str) -> tuple:
    """Return ``(realpath, size, mtime_ns)``: the cache key of a file's frame index."""
    st = os.stat(path)
    return (os.path.realpath(path), st.st_size, st.st_mtime_ns)


def cached_index(path: str) -> FrameIndex | None:
    """The :class:`FrameIndex` of ``path`` this process already holds, else None.

    None also when the file changed (another size or modification time) since it was indexed.
    """
    key = file_identity(path)
    with _CACHE_LOCK:
        return _INDEX_CACHE.get(key)


def seed_index(path: str, identity, index: FrameIndex) -> bool:
    """Take ``index``, built by another process, as the frame index of ``path``.

    ``identity`` is the :func:`file_identity` the index was built for (a tuple or list of
    realpath, size, mtime_ns). When the file no longer has it, nothing is stored and False
    is returned (the file is indexed again when opened). An index this process already
    holds is kept. Returns True when ``path`` now has an index from the cache.
    """
    key = file_identity(path)
    if list(key) != list(identity):
        return False
    with _CACHE_LOCK:
        _INDEX_CACHE.setdefault(key, index)
    return True


def forget_index(path: str | None = None) -> None:
    """Drop the cached frame index of ``path`` (every file's when None)."""
    with _CACHE_LOCK:
        if path is None:
            _INDEX_CACHE.clear()
        else:
            _INDEX_CACHE.pop(file_identity(path), None)


def check_file(path: str) -> None:
    """Raise VideoError for a path that cannot be a video file (missing, empty, a folder)."""
    if not os.path.exists(path):
        raise VideoError(f"{path}: no such file")
    if os.path.isdir(path):
        raise VideoError(f"{path}: is a folder with no images in it")
    if os.path.getsize(path) == 0:
        raise VideoError(f"{path}: the file is empty (0 bytes)")
    if not os.access(path, os.R_OK):
        raise VideoError(f"{path}: permission denied")


def open_container(path: str):
    """Open ``path`` with PyAV and return ``(container, video_stream)``.

    Raises
    ------
    VideoError
        Not a media file, no video stream (audio only) or a codec this build cannot decode.
    """
    check_file(path)
    try:
        container = av.open(path, metadata_errors="ignore")
    except av.error.InvalidDataError:
        raise VideoError(
            f"{path}: not a video file FFmpeg can read (invalid data; "
            "the file may be damaged, truncated or of another type)"
        ) from None
    except (av.error.FFmpegError, OSError) as exc:
        raise VideoError(f"{path}: cannot open: {exc}") from None
    try:
        if container.format.name in _BOGUS_FORMATS:
            raise VideoError(f"{path}: not a video file (looks like text)")
        videos = [s for s in container.streams.video if not _is_cover_art(s)]
        if not videos:
            if container.streams.audio:
                raise VideoError(f"{path}: contains audio only, no video stream")
            raise VideoError(f"{path}: contains no video stream")
        stream = videos[0]
        if stream.codec_context is None or stream.codec_context.codec is None:
            raise VideoError(f"{path}: video codec is not supported by this FFmpeg build")
        if stream.codec_context.name in ("ansi", "bintext", "xbin", "idf"):
            raise VideoError(f"{path}: not a video file (looks like text)")
    except VideoError:
        container.close()
        raise
    return container, stream


def _is_cover_art(stream) -> bool:
    """Attached pictures (album art in an audio file) are not a video."""
    disposition = getattr(stream, "disposition", None)
    try:
        return bool(disposition & av.stream.Disposition.attached_pic)
    except (TypeError, AttributeError):
        return False


def decode_loop(container, stream) -> Iterator:
    """Yield decoded video frames, skipping damaged packets and stopping at a cut-off end.

    Every reader of the package uses this loop so that frame ``i`` means the same thing in
    the index, in sequential iteration and after a seek.
    """
    demux = container.demux(stream)
    while True:
        try:
            packet = next(demux)
        except StopIteration:
            break
        except (av.error.FFmpegError, OSError):
            break  # truncated or damaged tail: keep what was decoded
        try:
            frames = packet.decode()
        except (av.error.InvalidDataError, av.error.FFmpegError):
            continue  # one bad packet: the decoder conceals, we move on
        yield from frames
    # demux() ends with a flush packet which drains the decoder; no explicit flush needed.


def build_index(path: str) -> FrameIndex:
    """Decode the video stream of ``path`` once and return its cached :class:`FrameIndex`.

    Raises
    ------
    VideoError
        When no frame at all can be decoded.
    """
    check_file(path)
    key = file_identity(path)
    with _CACHE_LOCK:
        if key in _INDEX_CACHE:
            return _INDEX_CACHE[key]
    container, stream = open_container(path)
    try:
        stream.thread_type = "AUTO"
        pts, keys = [], []
        last = None
        rotation = 0
        for frame in decode_loop(container, stream):
            p = frame.pts
            if p is None:
                # No timestamp at all: extrapolate so the index stays ordered.
                p = -1 if last is None else last + 1
            if not pts:
                # PyAV reports the display matrix angle counterclockwise.
                rotation = int(round(-(frame.rotation or 0) / 90.0)) * 90 % 360
            pts.append(p)
            keys.append(bool(frame.key_frame))
            last = p
        time_base = Fraction(stream.time_base) if stream.time_base else Fraction(1, 90000)
    finally:
        container.close()
    if not pts:
        raise VideoError(
            f"{path}: no video frame could be decoded (the file is truncated or damaged)"
        )
    arr = np.asarray(pts, dtype=np.int64)
    key_arr = np.asarray(keys, dtype=bool)
    if not key_arr[0]:
        key_arr[0] = True  # decoding from the start always works: treat frame 0 as one
    seekable = bool(arr[0] >= 0 and np.all(np.diff(arr) > 0))
    index = FrameIndex(arr, key_arr, time_base, rotation, seekable)
    with _CACHE_LOCK:
        _INDEX_CACHE[key] = index
    return index


def snap_rate(rate: Fraction, tolerance: float = 4e-4) -> Fraction:
    """Return the standard frame rate within ``tolerance`` (relative) of ``rate``, else it.

    A rate that is already whole or NTSC-style (denominator 1 or 1001) is kept as is; the
    tolerance is below the 0.1 % that separates 30 from 30000/1001.
    """
    rate = Fraction(rate)
    if rate.denominator in (1, 1001):
        return rate
    best = min(_STANDARD_RATES, key=lambda std: abs(float(rate) / float(std) - 1.0))
    if abs(float(rate) / float(best) - 1.0) < tolerance:
        return best
    return rate.limit_denominator(1001000)


def frame_rate(stream, index: FrameIndex) -> tuple[Fraction, bool]:
    """Return ``(fps, variable)`` from the stream header checked against decoded timestamps.

    ``fps`` is exact (e.g. ``Fraction(30000, 1001)``); for variable-rate video it is the mean
    rate. ``variable`` is True when frame intervals differ by more than rounding.
    """
    n = len(index.pts)
    header = stream.average_rate or stream.guessed_rate or stream.base_rate
    header = Fraction(header) if header else None
    if n < 2 or not index.seekable:
        return (snap_rate(header) if header else Fraction(25)), False
    d = np.diff(index.pts)
    med = float(np.median(d))
    tick = 1.0  # one pts unit of rounding is never "variable"
    variable = bool(np.any(np.abs(d - med) > max(2 * tick, 0.1 * med)))
    if variable:
        span = Fraction(int(index.pts[-1] - index.pts[0])) * index.time_base
        return snap_rate(Fraction(n - 1) / span), True
    # Mean interval, not median: a 1/1000 time base rounds 29.97 fps to 33 and 34 ms steps.
    span = Fraction(int(index.pts[-1] - index.pts[0])) * index.time_base
    measured = Fraction(n - 1) / span
    if header and abs(float(header) / float(measured) - 1.0) < 5e-3:
        return snap_rate(header), False
    return snap_rate(Fraction(measured)), False
