"""A long clip's prepared track, made once by a split render's parent and read by its chunks.

Without it every chunk of a split clip (:mod:`tssw.batch_split`) would load the whole
clip's landmarks, smooth the whole track and decode the whole video stream to index its
frames, only to render its own range. The parent does that once, writes the result to one
``.npz`` file in the chunk folder (shared storage, like the chunks' outputs) and each chunk
reads it back in milliseconds:

- the :class:`~tssw.modes.Clip` of :func:`tssw.pipeline.prepare_clip` for the whole video
  (``points`` (T, 68, 2), ``forehead`` (T, F, 2) or absent, ``weight`` (T,), frame size,
  fps): the modes still see the whole clip, so a neutral frame outside a chunk's range, or
  a smoothed track, is exactly the one-piece render's;
- the track report and ``found`` (T,) bool, the frames the tracker detected;
- the video's frame index (:class:`tssw.video.probe.FrameIndex`: (N,) pts, (N,) keyframe
  flags, time base, rotation) with the file identity it belongs to; a chunk whose file has
  the same identity (path, size, modification time) uses it instead of decoding the stream.
"""

from __future__ import annotations

import json
import os
import uuid
from fractions import Fraction

import numpy as np

from tssw.modes import Clip


def save(path, video_path, clip: Clip, report: dict, found: np.ndarray) -> str:
    """Write the prepared track of ``video_path`` to ``path`` (an ``.npz``, atomically)."""
    ident, index = known_index(video_path)  # cached in this process: the parent opened it
    meta = {"report": report, "size": list(clip.size), "fps": float(clip.fps),
            "identity": ident,
            "time_base": [index.time_base.numerator, index.time_base.denominator],
            "rotation": int(index.rotation), "seekable": bool(index.seekable)}  # fmt: skip
    arrays = {"points": np.asarray(clip.points, np.float64), "found": np.asarray(found, bool),
              "pts": index.pts, "keyframe": index.keyframe,
              "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8)}  # fmt: skip
    if clip.forehead is not None:
        arrays["forehead"] = np.asarray(clip.forehead, np.float64)
    if clip.weight is not None:
        arrays["weight"] = np.asarray(clip.weight, np.float64)
    path = str(path)
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.npz"
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load(path, video_path) -> tuple[Clip, dict, np.ndarray]:
    """``(clip, report, found)`` from :func:`save`'s file; seeds ``video_path``'s frame index."""
    # (tssw.video.probe the module: ``tssw.video.probe`` the attribute is the function)
    from tssw.video.probe import FrameIndex, seed_index

    with np.load(str(path), allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        clip = Clip(z["points"], z["forehead"] if "forehead" in z else None,
                    tuple(int(v) for v in meta["size"]), float(meta["fps"]),
                    weight=z["weight"] if "weight" in z else None)  # fmt: skip
        found = z["found"]
        index = FrameIndex(z["pts"], z["keyframe"], Fraction(*meta["time_base"]),
                           int(meta["rotation"]), bool(meta["seekable"]))  # fmt: skip
    seed_index(str(video_path), meta["identity"], index)
    return clip, meta["report"], found


def known_index(video_path) -> tuple:
    """``(identity, FrameIndex)`` of ``video_path``, for :func:`tssw.video.probe.seed_index`
    in another process (the identity as a list: it travels as JSON or pickle)."""
    from tssw.video.probe import build_index, file_identity

    ident = file_identity(str(video_path))
    return [ident[0], int(ident[1]), int(ident[2])], build_index(str(video_path))
