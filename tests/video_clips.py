"""Make small test clips with real encoders (PyAV), so video tests need no external data."""

from __future__ import annotations

import pathlib
from fractions import Fraction

import av
import numpy as np

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / "resources" / "sample" / "grid_bbaf2n.mpg"


def pattern_frame(i: int, width: int = 160, height: int = 128) -> np.ndarray:
    """A (H, W, 3) uint8 BGR frame that differs visibly from its neighbours (moving bar)."""
    y, x = np.mgrid[0:height, 0:width]
    img = np.empty((height, width, 3), np.uint8)
    img[..., 0] = (x * 255 // width).astype(np.uint8)
    img[..., 1] = (y * 255 // height).astype(np.uint8)
    img[..., 2] = (i * 4) % 256
    bar = (i * 5) % width
    img[:, bar : bar + 8] = 255
    img[(i * 3) % height : (i * 3) % height + 6, :] = 0
    return img


def has_encoder(name: str) -> bool:
    """Whether this PyAV build can encode with ``name``."""
    try:
        av.Codec(name, "w")
        return True
    except Exception:  # UnknownCodecError and friends
        return False


def make_clip(
    path,
    codec: str = "libx264",
    n: int = 64,
    rate=Fraction(25),
    size=(160, 128),
    audio: str | None = None,
    gop: int = 12,
    fmt: str | None = None,
    options: dict | None = None,
    container_options: dict | None = None,
    pix_fmt: str = "yuv420p",
) -> pathlib.Path:
    """Encode ``n`` pattern frames (and optionally a 440 Hz tone) into ``path``; return it."""
    path = pathlib.Path(path)
    w, h = size
    with av.open(str(path), "w", format=fmt, options=container_options or {}) as out:
        vs = out.add_stream(codec, rate=Fraction(rate))
        vs.width, vs.height, vs.pix_fmt = w, h, pix_fmt
        vs.codec_context.gop_size = gop
        if options:
            vs.options = options
        aus = None
        if audio:
            aus = out.add_stream(audio, rate=44100)
            aus.layout = "stereo"
        for i in range(n):
            frame = av.VideoFrame.from_ndarray(pattern_frame(i, w, h), format="bgr24")
            frame.pts = i
            frame.time_base = 1 / Fraction(rate)
            for p in vs.encode(frame):
                out.mux(p)
        for p in vs.encode(None):
            out.mux(p)
        if aus is not None:
            write_tone(out, aus, seconds=float(n / Fraction(rate)))
    return path


def write_tone(out, stream, seconds: float, rate: int = 44100) -> None:
    """Mux a stereo 440 Hz tone of ``seconds`` into ``stream`` (any audio encoder)."""
    total = int(round(seconds * rate))
    block = 1024
    done = 0
    while done < total:
        k = min(block, total - done)
        t = (np.arange(done, done + k) / rate).astype(np.float32)
        tone = 0.2 * np.sin(2 * np.pi * 440 * t, dtype=np.float32)
        arr = np.stack([tone, tone])
        frame = av.AudioFrame.from_ndarray(arr, format="fltp", layout="stereo")
        frame.sample_rate = rate
        frame.pts = done
        frame.time_base = Fraction(1, rate)
        for p in stream.encode(frame):
            out.mux(p)
        done += k
    for p in stream.encode(None):
        out.mux(p)


def make_audio_only(path, seconds: float = 1.0) -> pathlib.Path:
    """An AAC ``.m4a`` with no video stream."""
    with av.open(str(path), "w", format="mp4") as out:
        s = out.add_stream("aac", rate=44100)
        s.layout = "stereo"
        write_tone(out, s, seconds)
    return pathlib.Path(path)


def audio_seconds(path) -> float:
    """Decoded audio duration of ``path`` in seconds (priming samples excluded when flagged)."""
    with av.open(str(path)) as c:
        a = c.streams.audio[0]
        samples = sum(f.samples for f in c.decode(a))
        return samples / a.codec_context.sample_rate


def stream_seconds(path, kind: str = "audio") -> float:
    """The duration the container records for the first stream of ``kind``."""
    with av.open(str(path)) as c:
        s = c.streams.audio[0] if kind == "audio" else c.streams.video[0]
        return float(s.duration * s.time_base)
