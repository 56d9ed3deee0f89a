"""Re-encode a frame range of a video to H.264/MP4 with its audio: decode thread + encode thread.

The smallest complete use of the reader and writer, used by tests and ``tssw bench video``.
"""

from __future__ import annotations

import queue
import threading

from tssw.errors import Cancelled
from tssw.video import open_video
from tssw.video.buffers import MAX_DEPTH, queue_depth
from tssw.video.writer import VideoWriter

_END = object()


def transcode(
    src,
    dst,
    *,
    start: int = 0,
    stop: int | None = None,
    progress=None,
    cancel=None,
    crf: int = 18,
    preset: str = "medium",
    threaded: bool = True,
    decode_thread: bool = True,
    overwrite: bool = False,
) -> dict:
    """Re-encode frames ``start <= i < stop`` of ``src`` into ``dst`` with the matching audio.

    Parameters
    ----------
    src, dst : str
        Input video (any format :func:`tssw.video.open_video` reads) and output ``.mp4``.
    start, stop : int
        Frame range (``stop`` None: to the end).
    progress : callable(done, total), optional
        Called after each frame.
    cancel : object with ``is_set()``, optional
        When set, the export stops, its temporary file is deleted and Cancelled is raised.
    threaded, decode_thread : bool
        Encode on the writer's worker thread / decode on a separate thread.
    overwrite : bool
        Replace an existing ``dst`` (refused otherwise, see :mod:`tssw.outputs`).

    Returns
    -------
    dict
        ``frames`` written, ``audio`` mode ("copy", "aac" or "none"), ``encoder``.

    Raises
    ------
    Cancelled
        When ``cancel`` was set; no output file exists afterwards.
    """
    with open_video(src) as reader:
        info = reader.info
        n = info.frame_count
        stop = n if stop is None else min(int(stop), n)
        start = max(0, int(start))
        if start >= stop:
            raise ValueError(f"empty frame range {start}..{stop} (the video has {n} frames)")
        total = stop - start
        vfr = info.variable_frame_rate
        ts = reader.timestamps()
        t0 = float(ts[start]) if vfr else start / float(info.fps)
        t1 = (float(ts[stop - 1]) + 1 / float(info.fps)) if vfr else stop / float(info.fps)
        writer = VideoWriter(
            dst,
            info.width,
            info.height,
            info.fps,
            audio_source=None if info.is_still or not info.has_audio else src,
            audio_range=(t0, t1),
            crf=crf,
            preset=preset,
            timestamps=ts[start:stop] if vfr else None,
            threaded=threaded,
            input_path=src,
            overwrite=overwrite,
        )
        with writer:
            frames = reader.frames(start, stop)
            source = read_ahead(frames) if decode_thread else frames
            try:
                for done, (_, frame) in enumerate(source, 1):
                    if cancel is not None and cancel.is_set():
                        raise Cancelled(f"export to {dst} cancelled; no file was written")
                    writer.write(frame)
                    if progress is not None:
                        progress(done, total)
            finally:
                source.close()
        return {
            "frames": writer.frames_written,
            "audio": writer.audio.mode if writer.audio else "none",
            "encoder": writer.encoder,
        }


def read_ahead(frames, size: int | None = None):
    """Run the generator ``frames`` on a thread; yield its items through a bounded queue.

    Decoding then overlaps the consumer's work. An exception in the producer is re-raised
    in the consumer; closing this generator stops the producer and joins its thread.
    ``size`` items at most wait in the queue; None bounds it by bytes from the first
    ``(index, frame)`` item (:func:`tssw.video.buffers.queue_depth`: 8 up to 1080p, 2 at 4K).
    """
    q: queue.Queue = queue.Queue(maxsize=size or MAX_DEPTH)
    stop = threading.Event()

    def work():
        limit = size
        try:
            for item in frames:
                if limit is None:  # the first item: its size sets the depth
                    frame = item[1] if isinstance(item, tuple) and len(item) > 1 else item
                    limit = queue_depth(getattr(frame, "nbytes", 1))
                while not stop.is_set():
                    if limit < q.maxsize and q.qsize() >= limit:  # a big frame: fewer
                        stop.wait(0.005)
                        continue
                    try:
                        q.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    break
            q.put((_END, None))
        except BaseException as exc:  # handed to the consumer
            q.put((_END, exc))
        finally:
            frames.close()

    thread = threading.Thread(target=work, name="tssw-decode", daemon=True)
    thread.start()
    try:
        while True:
            item = q.get()
            if item[0] is _END:
                if item[1] is not None:
                    raise item[1]
                return
            yield item
    finally:
        stop.set()
        while thread.is_alive():  # unblock a producer waiting on a full queue
            try:
                q.get_nowait()
            except queue.Empty:
                thread.join(0.05)
