"""How many threads FFmpeg's decoders, x264 and swscale use in this process (default: theirs).

By default each decoder, encoder and pixel-format converter (swscale: the reader's
to-BGR, the writer's to-YUV) sizes its thread pool by the machine's cores (x264: 1.5 per
core plus look-ahead; a decoder: frame threads), which suits one render on the machine. A
batch worker that shares the machine with others (two clips or two chunks of a split clip
on two cores) is better with fewer: there the pools only take turns on the cores the other
worker needs. Measured here on the 2,400-frame half of the bench's long clip (360x288,
veryfast): 11.1 s CPU with the codecs' pools, 10.3 s with one thread each; 400 frames'
conversions to BGR and back took 0.35 s (0.19 s CPU) with swscale's threads against
0.12 s with one, the same pixels. :func:`set_codec_threads` is process-wide, like
``cv2.setNumThreads``; readers and writers opened (frames converted) after the call use it.
"""

from __future__ import annotations

_THREADS: list[int | None] = [None]


def set_codec_threads(n: int | None) -> None:
    """Use ``n`` threads per decoder and encoder from now on (None: FFmpeg's and x264's own)."""
    if n is not None and int(n) < 1:
        raise ValueError(f"codec threads must be 1 or more, got {n}")
    _THREADS[0] = None if n is None else int(n)


def codec_threads() -> int | None:
    """The thread count :func:`set_codec_threads` gave, or None (the codecs' own)."""
    return _THREADS[0]


def apply(codec_context) -> None:
    """Give a PyAV codec context, before it opens, the thread count set for this process."""
    n = _THREADS[0]
    if n is not None:
        codec_context.thread_count = n


def scaler_threads() -> int:
    """Threads for a swscale conversion: the count set, or 0 (swscale's own choice)."""
    return _THREADS[0] or 0
