"""Write H.264/MP4 with the source's audio, under a temporary name renamed when complete.

The frame rate is exact: the codec time base is ``1 / fps`` as a Fraction and frame ``i``
gets pts ``i``, so 30000/1001 stays 30000/1001 (the MP4 track timescale becomes 30000).
Given ``timestamps`` (seconds per frame, for variable-rate sources) the time base is
1/90000 and each frame keeps its own time. Encoding can run on a worker thread fed by a
bounded queue, so the caller (decoding, warping) and libx264 overlap.
"""

from __future__ import annotations

import errno
import os
import queue
import threading
from fractions import Fraction

import av
import numpy as np

from tssw import outputs
from tssw.errors import OutputError, VideoError
from tssw.video import codec_threads
from tssw.video.audio import AudioCarrier
from tssw.video.buffers import BIG_FRAME, queue_depth, return_large_buffers

#: H.264 encoders in order of preference; the first one that opens is used.
H264_ENCODERS = ("libx264", "libopenh264", "h264_nvenc", "h264_qsv", "h264_vaapi", "h264_mf")
X264_PRESETS = (
    "ultrafast", "superfast", "veryfast", "faster", "fast",
    "medium", "slow", "slower", "veryslow", "placebo",
)  # fmt: skip
_STOP = object()
#: How long an abort waits for the encoder thread before leaving it (a daemon) behind.
ABORT_WAIT_S = 10.0


_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


class VideoWriter:
    """Encode (H, W, 3) uint8 BGR frames to an H.264 MP4.

    Parameters
    ----------
    path : str
        Output ``.mp4``; checked and written as :mod:`tssw.outputs` says (a hidden
        temporary in the same folder, renamed at close, deleted on failure).
    width, height : int
        Frame size. Odd sizes are padded by one replicated row/column (yuv420p needs even);
        ``output_size`` says what was written.
    fps : Fraction, int or float
        Frame rate; pass the source's Fraction to keep it exact (a float is converted with
        ``limit_denominator``, so 29.97 becomes 2997/100: prefer the Fraction).
    audio_source : str, optional
        File whose first audio stream is carried over (copied or re-encoded to AAC).
    audio_range : (float, float), optional
        Seconds ``(t0, t1)`` of the source's video timeline to keep (the exported frames).
    crf : int
        x264 constant rate factor, 0 (lossless) to 51; 18 is visually transparent.
    preset : str
        x264 speed preset (``"ultrafast"`` ... ``"veryslow"``).
    timestamps : (N,) array of float, optional
        Seconds of each frame (variable frame rate); frame ``i`` is shown at
        ``timestamps[i] - timestamps[0]``.
    threaded : bool
        Encode on a worker thread (bounded queue of ``queue_size`` frames; None: by bytes,
        :func:`tssw.video.buffers.queue_depth`, 8 frames up to 1080p, 2 at 4K).
    input_path : str, optional
        The video being edited: writing over it is refused, like ``audio_source``.
    overwrite : bool
        Replace an existing ``path`` (refused otherwise).
    keyframe_seconds : float
        At most this many seconds between keyframes (x264's default is 250 frames), so an
        edited clip reopened in the editor scrubs fast: a random frame decodes from the
        keyframe before it.
    """

    def __init__(
        self,
        path,
        width: int,
        height: int,
        fps,
        *,
        audio_source=None,
        audio_range=None,
        crf: int = 18,
        preset: str = "medium",
        timestamps=None,
        threaded: bool = True,
        queue_size: int | None = None,
        input_path=None,
        keyframe_seconds: float = 1.0,
        overwrite: bool = False,
    ):
        self.path = os.path.abspath(str(path))
        self.keyframe_seconds = float(keyframe_seconds)
        self.width, self.height = int(width), int(height)
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"frame size must be positive, got {width}x{height}")
        self.fps = (
            Fraction(fps).limit_denominator(1001000) if isinstance(fps, float) else Fraction(fps)
        )
        if self.fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        if not 0 <= int(crf) <= 51:
            raise ValueError(f"crf must be within 0..51, got {crf}")
        if preset not in X264_PRESETS:
            raise ValueError(f"unknown preset {preset!r}; use one of {', '.join(X264_PRESETS)}")
        self.path = outputs.check_output(
            self.path, "video", inputs=(audio_source, input_path), overwrite=overwrite
        )
        self.timestamps = None if timestamps is None else np.asarray(timestamps, np.float64)
        self.temp_path = outputs.temp_path(self.path)
        return_large_buffers()  # frame-sized buffers: unmapped when freed, no heap growth
        self.output_size = (self.width + self.width % 2, self.height + self.height % 2)
        self.frames_written = 0
        self._error: BaseException | None = None
        self._closed = False
        self._aborting = False
        try:
            self._container = av.open(self.temp_path, "w", format="mp4")
        except (av.error.FFmpegError, OSError) as exc:
            outputs.discard(self.temp_path)
            raise VideoError(f"{self.path}: cannot create the output: {exc}") from None
        try:
            self._stream = self._add_video_stream(int(crf), preset)
            self.audio = None
            if audio_source is not None:
                t0, t1 = audio_range if audio_range is not None else (None, None)
                self.audio = AudioCarrier(self._container, str(audio_source), t0, t1)
        except BaseException:
            self._discard()
            raise
        self._queue: queue.Queue | None = None
        self._thread = None
        if threaded:
            if queue_size is None:
                queue_size = queue_depth(self.width * self.height * 3)
            self._queue = queue.Queue(maxsize=max(1, int(queue_size)))
            self._thread = threading.Thread(target=self._worker, name="tssw-encode", daemon=True)
            self._thread.start()

    # -- setup -----------------------------------------------------------------------
    def _add_video_stream(self, crf: int, preset: str):
        w, h = self.output_size
        last_error = None
        for name in H264_ENCODERS:
            try:
                stream = self._container.add_stream(name, rate=self.fps)
            except (av.error.FFmpegError, ValueError, av.codec.codec.UnknownCodecError) as exc:
                last_error = exc
                continue
            stream.width, stream.height = w, h
            stream.pix_fmt = "yuv420p"
            if self.timestamps is None:
                stream.codec_context.time_base = 1 / self.fps
            else:
                stream.codec_context.time_base = Fraction(1, 90000)
            gop = max(1, round(float(self.fps) * self.keyframe_seconds))
            stream.codec_context.gop_size = gop
            if name == "libx264":
                stream.options = {"crf": str(crf), "preset": preset, "keyint": str(gop)}
                if w * h >= BIG_FRAME:  # 4K: x264's look-ahead frames are ~120 MB of RSS
                    stream.options["x264-params"] = "rc-lookahead=5:sync-lookahead=0"
            codec_threads.apply(stream.codec_context)  # a batch worker's own count
            self.encoder = name
            return stream
        raise VideoError(f"no H.264 encoder is available in this FFmpeg build ({last_error})")

    # -- writing ---------------------------------------------------------------------
    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def write(self, frame_bgr: np.ndarray) -> None:
        """Queue one (height, width, 3) uint8 BGR frame for encoding."""
        if self._closed:
            raise VideoError(f"{self.path}: writer is closed")
        self._raise_worker_error()
        f = np.asarray(frame_bgr)
        if f.shape != (self.height, self.width, 3) or f.dtype != np.uint8:
            raise ValueError(
                f"frame must be ({self.height}, {self.width}, 3) uint8, got {f.shape} {f.dtype}"
            )
        if self.timestamps is not None and self.frames_written >= len(self.timestamps):
            raise ValueError(f"more frames than the {len(self.timestamps)} timestamps given")
        if self._queue is None:
            self._encode(f, self.frames_written)
        else:
            # Copy: the caller may reuse its buffer while the worker still holds this one.
            self._put((np.array(f, copy=True), self.frames_written))
        self.frames_written += 1

    def _put(self, item) -> None:
        while True:
            try:
                self._queue.put(item, timeout=0.2)
                return
            except queue.Full:
                self._raise_worker_error()

    def _encode(self, f: np.ndarray, i: int) -> None:
        if f.shape[:2] != (self.output_size[1], self.output_size[0]):
            f = np.pad(f, ((0, self.height % 2), (0, self.width % 2), (0, 0)), mode="edge")
        frame = av.VideoFrame.from_ndarray(f, format="bgr24")
        frame = frame.reformat(format="yuv420p", threads=codec_threads.scaler_threads())
        if self.timestamps is None:
            frame.pts = i
            t = i / self.fps
        else:
            t = self.timestamps[i] - self.timestamps[0]
            frame.pts = int(round(t * 90000))
        frame.time_base = self._stream.codec_context.time_base
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        if self.audio is not None:
            self.audio.pump(float(t) + 0.5)  # keep audio half a second ahead: interleaved

    def _worker(self) -> None:
        while True:
            try:
                item = self._queue.get(timeout=0.2)
            except queue.Empty:
                if self._aborting:
                    return
                continue
            if item is _STOP:
                return
            if self._error is not None:
                continue  # drain after a failure so producers never block
            try:
                self._encode(*item)
            except BaseException as exc:  # reported to the producer by write()/close()
                self._error = exc

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            exc = self._error
            if getattr(exc, "errno", None) in _FULL:
                raise OutputError(outputs.describe_os_error(exc, self.path)) from None
            if isinstance(exc, av.error.FFmpegError | OSError):
                raise VideoError(f"{self.path}: encoding failed: {exc}") from exc
            raise exc

    def _stop_worker(self) -> None:
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join()
            self._thread = None

    # -- ending ----------------------------------------------------------------------
    def close(self) -> None:
        """Finish encoding, mux the rest of the audio and rename the file into place."""
        if self._closed:
            return
        try:
            self._stop_worker()
            self._raise_worker_error()
            if self.frames_written == 0:
                raise VideoError(f"{self.path}: no frame was written")
            for packet in self._stream.encode(None):
                self._container.mux(packet)
            if self.audio is not None:
                self.audio.finish()
            self._container.close()
            outputs.commit(self.temp_path, self.path)
            self._closed = True
        except OSError as exc:  # disk full while flushing: one line, nothing left
            self.abort()
            if exc.errno in _FULL:
                raise OutputError(outputs.describe_os_error(exc, self.path)) from None
            raise VideoError(f"{self.path}: encoding failed: {exc}") from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Stop and delete the temporary file; nothing is left at ``path``."""
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._error = self._error or VideoError("aborted")  # worker drains the queue
            # ... and leaves when it is empty: abort never puts into the queue, so a Ctrl-C
            # or SIGTERM raised in this thread inside the queue's own code cannot leave it
            # waiting there for ever; a worker still busy after 10 s is left behind.
            self._aborting = True
            self._thread.join(ABORT_WAIT_S)
            if self._thread.is_alive():
                outputs.discard(self.temp_path)  # the container is still in the worker's use
                return
            self._thread = None
        self._discard()

    def _discard(self) -> None:
        if getattr(self, "audio", None) is not None:
            self.audio.close()
        try:
            self._container.close()
        except (av.error.FFmpegError, OSError, ValueError):
            pass  # a half-written MP4 may fail to finalize; it is deleted anyway
        outputs.discard(self.temp_path)
