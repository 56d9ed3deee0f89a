"""Carry a source file's audio into an output container, cut to a time range.

Codecs MP4 holds (AAC, MP3, AC-3, E-AC-3, ALAC) are stream-copied: no quality loss, cut at
packet boundaries (an AAC packet is 1024 samples, 23 ms at 44.1 kHz). Anything else (MP2
from MPEG-1, PCM, Vorbis, WMA...) is decoded, cut to the sample and re-encoded to AAC.
Times are seconds on the *video* timeline of the source: 0 is its first video frame.
"""

from __future__ import annotations

from fractions import Fraction

import av
import numpy as np

from tssw.errors import VideoError

#: Audio codecs the MP4 muxer accepts as they are (by decoder name: FFmpeg decodes MP3
#: with ``mp3float``, AC-3 with ``ac3_fixed`` on some builds).
MP4_AUDIO = {"aac", "aac_fixed", "mp3", "mp3float", "ac3", "ac3_fixed", "eac3", "alac"}
#: AAC layouts by channel count; other counts are mixed down to stereo.
AAC_LAYOUTS = {1: "mono", 2: "stereo", 3: "3.0", 4: "4.0", 5: "5.0", 6: "5.1", 8: "7.1"}


def aac_layout(codec_context) -> str:
    """The AAC layout for a decoded stream: by its channel count, never its layout name
    (WMA reports "1 channels", which the AAC encoder refuses)."""
    layout = codec_context.layout
    n = layout.nb_channels if layout is not None else 0
    return AAC_LAYOUTS.get(n or 2, "stereo")


def _video_start(container) -> float:
    """Seconds of the first video packet's pts (the zero of the video timeline)."""
    if not container.streams.video:
        return 0.0
    v = container.streams.video[0]
    if v.start_time is not None and v.time_base:
        return float(v.start_time * v.time_base)
    return 0.0


class AudioCarrier:
    """Copy or re-encode one audio stream of ``source`` into ``out`` between ``t0`` and ``t1``.

    Create it before the first packet is muxed (it adds the output stream), call
    :meth:`pump` as video advances to keep the file interleaved, then :meth:`finish`.

    Parameters
    ----------
    out : av.container.OutputContainer
        The MP4 being written.
    source : str
        File whose first audio stream is carried (no audio stream: nothing happens).
    t0, t1 : float or None
        Range on the source's video timeline in seconds; None means its start / its end.
    """

    def __init__(self, out, source: str, t0: float | None = None, t1: float | None = None):
        self.mode = "none"
        self._src = None
        try:
            self._src = av.open(str(source))
        except (av.error.FFmpegError, OSError) as exc:
            raise VideoError(f"{source}: cannot read its audio: {exc}") from None
        if not self._src.streams.audio:
            self._src.close()
            self._src = None
            return
        self._in = self._src.streams.audio[0]
        self._zero = _video_start(self._src)
        self.t0 = max(0.0, float(t0 or 0.0))
        self.t1 = float("inf") if t1 is None else float(t1)
        if self.t1 <= self.t0:
            raise ValueError(f"audio range ({t0}, {t1}) is empty")
        name = self._in.codec_context.name
        if name in MP4_AUDIO:
            self.mode = "copy"
            self._out = out.add_stream_from_template(self._in)
        else:
            self.mode = "aac"
            rate = self._in.codec_context.sample_rate or 48000
            self._out = out.add_stream("aac", rate=rate)
            self._layout = aac_layout(self._in.codec_context)
            self._out.layout = self._layout
            self._out.bit_rate = 192000
            # FFmpeg's "fast" coder: at this rate its maintainers found it sounds better than
            # the default "twoloop" and it takes less than half the CPU (3 s of GRID's MP2
            # audio: 0.106 -> 0.047 s, as much as the video's encode in a 75-frame clip).
            self._out.options = {"aac_coder": "fast"}
            self._rate = rate
            self._resampler = av.AudioResampler(format="fltp", layout=self._layout, rate=rate)
            self._written = 0  # output samples so far: the next frame's pts
            self._cursor = 0.0  # video-timeline time of the next resampled sample
        self._out_container = out
        self._packets = self._src.demux(self._in)
        self._done = False
        self.seconds = 0.0  # audio time muxed so far (from t0)

    # -- public ----------------------------------------------------------------------
    def pump(self, until: float) -> None:
        """Mux audio up to ``until`` seconds after ``t0`` (the video time written so far)."""
        if self.mode == "none" or self._done:
            return
        while not self._done and self.seconds < until:
            self._step()

    def finish(self) -> None:
        """Mux the rest of the range, flush the encoder and close the source."""
        if self.mode != "none":
            while not self._done:
                self._step()
            if self.mode == "aac":
                for packet in self._out.encode(None):
                    self._out_container.mux(packet)
        self.close()

    def close(self) -> None:
        """Close the source file (safe to call twice)."""
        if self._src is not None:
            self._src.close()
            self._src = None

    # -- internals -------------------------------------------------------------------
    def _next_packet(self):
        try:
            return next(self._packets)
        except (StopIteration, av.error.FFmpegError, OSError):
            return None

    def _step(self) -> None:
        packet = self._next_packet()
        if packet is None:
            self._done = True
            if self.mode == "aac":
                self._cut_and_encode(None)  # drain the resampler
            return
        if self.mode == "copy":
            self._copy(packet)
        else:
            try:
                frames = packet.decode()
            except av.error.FFmpegError:
                return
            for frame in frames:
                self._cut_and_encode(frame)

    def _copy(self, packet) -> None:
        if packet.pts is None or packet.size == 0:
            return
        tb = packet.time_base
        start = float(packet.pts * tb) - self._zero
        dur = float((packet.duration or 0) * tb)
        # Whole packets only: keep one if more than half of it lies inside the range.
        if start + dur / 2 < self.t0:
            return
        if start + dur / 2 > self.t1:
            self._done = True
            return
        shift = int(round((self.t0 + self._zero) / tb))
        packet.pts -= shift
        if packet.dts is not None:
            packet.dts -= shift
        packet.stream = self._out
        self._out_container.mux(packet)
        self.seconds = start + dur - self.t0

    def _cut_and_encode(self, frame) -> None:
        if frame is not None and frame.pts is not None:
            self._cursor = float(frame.pts * frame.time_base) - self._zero
        # Same rate and layout: the resampler only converts the sample format, so output
        # samples map to [cursor, cursor + n / rate) without delay.
        for f in self._resampler.resample(frame):
            arr = f.to_ndarray()  # (channels, samples) float32, planar
            n = arr.shape[1]
            start = self._cursor
            self._cursor += n / self._rate
            if start >= self.t1:
                self._done = True
                return
            a = max(int(round((self.t0 - start) * self._rate)), 0)
            b = n if not np.isfinite(self.t1) else int(round((self.t1 - start) * self._rate))
            b = min(b, n)
            if b <= a:
                continue
            cut = av.AudioFrame.from_ndarray(
                np.ascontiguousarray(arr[:, a:b]), format="fltp", layout=self._layout
            )
            cut.sample_rate = self._rate
            cut.pts = self._written
            cut.time_base = Fraction(1, self._rate)
            self._written += b - a
            for packet in self._out.encode(cut):
                self._out_container.mux(packet)
        self.seconds = self._written / self._rate
