"""Memory of frame buffers: queue depths by bytes, and large buffers given back to the OS.

A 4K BGR frame is 24.9 MB. Two things made a 4K render hold 1.6 GB (``tssw bench memory``):

* the decode and encode queues held 8 frames each whatever their size (400 MB at 4K):
  :func:`queue_depth` bounds a queue by :data:`QUEUE_BYTES` instead (8 frames up to 1080p,
  2 at 4K);
* the decoder's frame threads and x264's look-ahead each hold several frames
  (:data:`BIG_FRAME`);
* glibc's malloc raises its mmap threshold after the first large ``free`` (up to 32 MB), so
  frame-sized buffers then come from the threads' heaps, which fragment and are never
  returned: :func:`return_large_buffers` pins the threshold at 1 MiB (glibc only, once per
  process), so every frame buffer is its own mapping, unmapped when freed.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

#: Pixels from which a frame is "big" (4K is 8.3 MP): the decoder uses slice threads
#: instead of frame threads and x264 looks 5 frames ahead instead of 10 (together 170 MB).
BIG_FRAME = 3200 * 1800
#: Bytes one frame queue may hold (frames of at least this size still get 2 slots).
QUEUE_BYTES = 64 << 20
MAX_DEPTH = 8
MIN_DEPTH = 2
_M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter
_pinned = False


def queue_depth(frame_bytes: int, budget: int = QUEUE_BYTES) -> int:
    """Frames a queue may hold: ``budget // frame_bytes`` clipped to [2, 8]."""
    return max(MIN_DEPTH, min(MAX_DEPTH, int(budget) // max(int(frame_bytes), 1)))


def return_large_buffers(threshold: int = 1 << 20) -> bool:
    """Pin glibc's mmap threshold (True when done; False on other C libraries)."""
    global _pinned
    if _pinned:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        _pinned = bool(libc.mallopt(_M_MMAP_THRESHOLD, int(threshold)))
    except (OSError, AttributeError):  # musl and others have no mallopt
        return False
    return _pinned
