"""Video metadata: :class:`VideoInfo` and :func:`probe` which fills it from a real decode."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from fractions import Fraction

from tssw.video.probe import build_index, frame_rate, open_container


@dataclass(frozen=True)
class VideoInfo:
    """What a video is, as the rest of TSSW Studio needs it.

    Attributes
    ----------
    path : str
        The file (or folder / printf pattern for an image sequence).
    width, height : int
        Size of the frames the reader yields, in pixels, *after* rotation is applied.
    fps : Fraction
        Exact frame rate, e.g. ``Fraction(30000, 1001)`` or ``Fraction(25)``; for a
        variable-rate video the mean rate (then use ``reader.timestamps()``).
    frame_count : int
        The number of frames decoding really yields (not the header's claim).
    duration : float
        Seconds from the first frame's start to the last frame's end.
    rotation : int
        Clockwise degrees (0, 90, 180, 270) the stored frames were turned to show upright.
    has_audio : bool
        Whether the file has an audio stream.
    video_codec, audio_codec : str or None
        FFmpeg codec names (``"h264"``, ``"aac"``, ``"png"``...); None when absent.
    variable_frame_rate : bool
        True when frame intervals are not constant.
    is_still : bool
        True for a still image or an image sequence.
    container : str
        FFmpeg demuxer name (``"mov,mp4,m4a,3gp,3g2,mj2"``, ``"mpeg"``, ``"image"``...).
    header_frame_count : int
        The frame count the container claimed (0 when it gives none).
    """

    path: str
    width: int
    height: int
    fps: Fraction
    frame_count: int
    duration: float
    rotation: int = 0
    has_audio: bool = False
    video_codec: str | None = None
    audio_codec: str | None = None
    variable_frame_rate: bool = False
    is_still: bool = False
    container: str = ""
    header_frame_count: int = 0

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (``fps`` as ``"30000/1001"`` plus ``fps_float``)."""
        d = asdict(self)
        d["fps"] = f"{self.fps.numerator}/{self.fps.denominator}"
        d["fps_float"] = float(self.fps)
        return d

    def to_json(self) -> str:
        """Return :meth:`to_dict` as indented JSON."""
        return json.dumps(self.to_dict(), indent=2)


def probe(path: str) -> VideoInfo:
    """Return the :class:`VideoInfo` of a video file, counting frames by decoding (cached).

    Raises
    ------
    VideoError
        Missing, empty, not a video, audio only, unsupported codec, or nothing decodable.
    """
    index = build_index(path)
    container, stream = open_container(path)
    try:
        cc = stream.codec_context
        width, height = cc.width, cc.height
        if index.rotation in (90, 270):
            width, height = height, width
        fps, variable = frame_rate(stream, index)
        n = len(index.pts)
        if variable:
            span = Fraction(int(index.pts[-1] - index.pts[0])) * index.time_base
            duration = float(span + span / max(n - 1, 1))
        else:
            duration = float(n / fps)
        audio = container.streams.audio
        return VideoInfo(
            path=str(path),
            width=int(width),
            height=int(height),
            fps=fps,
            frame_count=n,
            duration=duration,
            rotation=index.rotation,
            has_audio=bool(audio),
            video_codec=cc.name,
            audio_codec=audio[0].codec_context.name if audio and audio[0].codec_context else None,
            variable_frame_rate=variable,
            is_still=False,
            container=container.format.name,
            header_frame_count=int(stream.frames or 0),
        )
    finally:
        container.close()
