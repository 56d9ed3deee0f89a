"""Video in and out on PyAV: metadata, streaming and random-access reading, H.264 writing.

``open_video(path)`` returns a reader for a video file, a still image, a folder of images or
a printf pattern (``img_%04d.png``); ``VideoWriter`` encodes H.264/MP4 with the source's
audio; ``transcode`` joins both on two threads. Frames are (H, W, 3) uint8 BGR.
"""

from __future__ import annotations

from tssw.errors import VideoError
from tssw.video.images import ImageSequenceReader, is_image_path
from tssw.video.info import VideoInfo, probe
from tssw.video.reader import VideoReader


def open_video(path, *, fps=None, cache_size: int = 16):
    """Open a video, still or image sequence for reading.

    Parameters
    ----------
    path : str or os.PathLike
        Video file, image file, folder of images or printf pattern.
    fps : Fraction or int, optional
        Rate for stills and image sequences (default 25); ignored for video files.
    cache_size : int
        Frames kept by ``reader.frame(i)``.

    Returns
    -------
    VideoReader or ImageSequenceReader
        Both have ``info``, iteration, ``frames(start, stop)``, ``frame(i)``,
        ``timestamps()`` and work as context managers.

    Raises
    ------
    VideoError
        With a message naming the problem (missing, empty, not a video, audio only,
        truncated with nothing decodable, unsupported codec).
    """
    path = str(path)
    if is_image_path(path):
        return ImageSequenceReader(path, fps=25 if fps is None else fps)
    return VideoReader(path, cache_size=cache_size)


def __getattr__(name):
    # The writer pulls in encoder setup; import it on first use only.
    if name == "VideoWriter":
        from tssw.video.writer import VideoWriter

        return VideoWriter
    if name == "transcode":
        from tssw.video.transcoder import transcode

        return transcode
    raise AttributeError(name)


__all__ = [
    "ImageSequenceReader",
    "VideoError",
    "VideoInfo",
    "VideoReader",
    "VideoWriter",
    "open_video",
    "probe",
    "transcode",
]
