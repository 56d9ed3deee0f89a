"""Shared data for the render tests: the bundled sample, its landmarks, derived real clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np

SAMPLE = Path(__file__).resolve().parents[1] / "resources" / "sample" / "grid_bbaf2n.mpg"


def sample_frames(n: int | None = None) -> list[np.ndarray]:
    from tssw.video import open_video

    with open_video(SAMPLE) as r:
        return [f for _, f in r.frames(0, n)]


def write_clip(path, frames, fps=25) -> Path:
    """Encode frames with the real H.264 writer (no audio)."""
    from tssw.video import VideoWriter

    h, w = frames[0].shape[:2]
    with VideoWriter(str(path), w, h, fps, crf=12, preset="ultrafast") as wr:
        for f in frames:
            wr.write(f)
    return Path(path)


class FrameList:
    """A writer stand-in for in-memory checks of the frames the render loop produces."""

    def __init__(self):
        self.frames = []

    def write(self, frame):
        self.frames.append(frame.copy())
