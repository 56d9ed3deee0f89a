"""Scrub proxies: an all-intra H.264 copy of a long-GOP clip, for fast random access.

A phone clip with a keyframe every 250 frames costs up to ~600 ms to show a random 720p
frame (decoding from the keyframe before it). The proxy has every frame a keyframe, so any
frame decodes alone (~5 ms at 720p). It has the source's size and frame count (frame ``i``
of the proxy is frame ``i`` of the source, lossy at CRF 20) and no audio; it is a preview
aid only: renders and exports always read the source. Proxies live in ``$TSSW_PROXIES``
or ``~/.cache/tssw/proxies``, named by the source's content hash, so one is made once.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from tssw.errors import Cancelled, VideoError

#: A 720p GOP longer than this many frames gets a proxy (scaled by the frame's area).
MAX_GOP_720P = 48
PROXY_CRF = 20


def proxy_dir() -> Path:
    """Folder of scrub proxies."""
    env = os.environ.get("TSSW_PROXIES")
    return Path(env) if env else Path.home() / ".cache" / "tssw" / "proxies"


def longest_gop(reader) -> int:
    """Frames in the clip's longest run from one keyframe to the next (1 for stills)."""
    keys = getattr(reader, "keyframe_indices", None)
    if keys is None:
        return 1
    keys = np.append(keys(), reader.info.frame_count)
    return int(np.max(np.diff(keys))) if len(keys) > 1 else int(reader.info.frame_count)


def needs_proxy(reader) -> bool:
    """True when random access would be slow: a GOP longer than :data:`MAX_GOP_720P`
    frames at 720p (longer GOPs are allowed for smaller frames, shorter for larger)."""
    info = reader.info
    limit = max(12, round(MAX_GOP_720P * 1280 * 720 / max(info.width * info.height, 1)))
    return longest_gop(reader) > limit


def proxy_path(path) -> Path:
    """Where the proxy of video ``path`` is (or would be) kept."""
    from tssw.landmarks.sequence import file_hash

    key = file_hash(str(path)).split(":")[-1][:24]
    return proxy_dir() / f"{key}-intra.mp4"


def existing_proxy(path, frame_count: int) -> Path | None:
    """The proxy of ``path`` if one was made before and has ``frame_count`` frames."""
    from tssw.video.info import probe

    out = proxy_path(path)
    if not out.is_file():
        return None
    try:
        return out if probe(str(out)).frame_count == frame_count else None
    except VideoError:
        return None


def make_proxy(path, progress=None, cancel=None) -> Path:
    """Write the all-intra proxy of ``path`` (or reuse the one made before); return its path.

    Parameters
    ----------
    progress : callable(done, total), optional
    cancel : object with ``is_set()``; when set, no proxy is left and Cancelled is raised.

    Raises
    ------
    VideoError when the source cannot be read or the proxy cannot be written.
    """
    from tssw.video import VideoWriter, open_video

    with open_video(str(path)) as reader:
        info = reader.info
        found = existing_proxy(path, info.frame_count)
        if found is not None:
            return found
        out = proxy_path(path)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise VideoError(f"{out.parent}: cannot create the proxy folder ({exc})") from None
        writer = VideoWriter(str(out), info.width, info.height, info.fps, crf=PROXY_CRF,
                             preset="ultrafast", keyframe_seconds=1 / float(info.fps),
                             overwrite=True,  # a stale proxy (other frame count) goes
                             timestamps=reader.timestamps() if info.variable_frame_rate
                             else None)  # fmt: skip
        try:
            for i, frame in reader.frames():
                if cancel is not None and cancel.is_set():
                    raise Cancelled("the proxy was cancelled")
                writer.write(frame)
                if progress is not None:
                    progress(i + 1, info.frame_count)
        except BaseException:
            writer.abort()
            raise
        writer.close()
    if existing_proxy(path, info.frame_count) is None:
        out.unlink(missing_ok=True)
        raise VideoError(f"{path}: the proxy lost frames; scrubbing reads the source")
    return out
