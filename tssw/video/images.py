"""Stills and image sequences read as videos (1 frame, or N frames at a chosen rate).

A sequence is a folder of images (sorted in natural order: ``img2`` before ``img10``) or a
printf pattern such as ``shots/img_%04d.png`` (numbers from the lowest found, without gaps).
Images are decoded lazily with OpenCV, which applies JPEG EXIF orientation.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Iterator
from fractions import Fraction

import cv2
import numpy as np

from tssw.errors import VideoError
from tssw.video.info import VideoInfo

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
_PATTERN = re.compile(r"%(0?\d*)d")


def is_image_path(path: str) -> bool:
    """Return True if ``path`` names a still, a folder of images or a printf pattern.

    An existing file is what it is: ``my%20dog.mp4`` is a video, not a pattern.
    """
    p = str(path)
    if os.path.isfile(p):
        return p.lower().endswith(IMAGE_EXTENSIONS)
    if os.path.isdir(p):
        return bool(_folder_files(p))
    if _PATTERN.search(os.path.basename(p)):
        return True
    return p.lower().endswith(IMAGE_EXTENSIONS)


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def _folder_files(folder: str) -> list[str]:
    names = [n for n in os.listdir(folder) if n.lower().endswith(IMAGE_EXTENSIONS)]
    return [os.path.join(folder, n) for n in sorted(names, key=_natural_key)]


def _pattern_files(pattern: str) -> list[str]:
    """Expand ``img_%04d.png`` to the consecutive existing files starting at the lowest."""
    m = _PATTERN.search(pattern)
    regex = re.escape(pattern[: m.start()]) + r"(\d+)" + re.escape(pattern[m.end() :])
    found = {}
    wildcard = glob.escape(pattern[: m.start()]) + "*" + glob.escape(pattern[m.end() :])
    for f in glob.glob(wildcard):
        mm = re.fullmatch(regex, f)
        if mm:
            found[int(mm.group(1))] = f
    if not found:
        return []
    files, k = [], min(found)
    while k in found:
        files.append(found[k])
        k += 1
    return files


def _read(path: str) -> np.ndarray:
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise VideoError(f"{path}: not an image OpenCV can read (damaged or another type)")
    return img


class ImageSequenceReader:
    """The :class:`~tssw.video.reader.VideoReader` interface over still images.

    Parameters
    ----------
    path : str
        An image file, a folder of images or a printf pattern.
    fps : Fraction or int
        Rate given to the sequence (25 by default).
    """

    def __init__(self, path: str, fps=25):
        self.path = str(path)
        if not os.path.isfile(self.path) and _PATTERN.search(os.path.basename(self.path)):
            files = _pattern_files(self.path)
            if not files:
                raise VideoError(f"{self.path}: no image matches this pattern")
        elif os.path.isdir(self.path):
            files = _folder_files(self.path)
            if not files:
                raise VideoError(f"{self.path}: is a folder with no images in it")
        else:
            if not os.path.exists(self.path):
                raise VideoError(f"{self.path}: no such file")
            if os.path.getsize(self.path) == 0:
                raise VideoError(f"{self.path}: the file is empty (0 bytes)")
            files = [self.path]
        self.files = files
        first = _read(files[0])
        h, w = first.shape[:2]
        self._first = first
        fps = Fraction(fps)
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        ext = os.path.splitext(files[0])[1].lower().lstrip(".")
        self.info = VideoInfo(
            path=self.path,
            width=w,
            height=h,
            fps=fps,
            frame_count=len(files),
            duration=float(len(files) / fps),
            video_codec={"jpg": "mjpeg", "jpeg": "mjpeg", "tif": "tiff"}.get(ext, ext),
            is_still=True,
            container="image",
            header_frame_count=len(files),
        )

    def __enter__(self) -> ImageSequenceReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Nothing is held open; present for the reader interface."""
        self._first = None

    def __len__(self) -> int:
        return self.info.frame_count

    def frame(self, i: int) -> np.ndarray:
        """Return image ``i`` as (H, W, 3) uint8 BGR; all images must share one size."""
        n = self.info.frame_count
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"frame {i} out of range: the sequence has {n} images")
        if i == 0 and self._first is not None:
            return self._first.copy()
        img = _read(self.files[i])
        if img.shape[:2] != (self.info.height, self.info.width):
            raise VideoError(
                f"{self.files[i]}: size {img.shape[1]}x{img.shape[0]} differs from the "
                f"sequence's {self.info.width}x{self.info.height}"
            )
        return img

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, image)`` for ``start <= index < stop``."""
        stop = self.info.frame_count if stop is None else min(stop, self.info.frame_count)
        for i in range(max(0, start), stop):
            yield i, self.frame(i)

    def __iter__(self) -> Iterator[np.ndarray]:
        for _, img in self.frames():
            yield img

    def timestamps(self) -> np.ndarray:
        """Return (N,) float64 seconds: ``i / fps``."""
        return np.arange(self.info.frame_count, dtype=np.float64) / float(self.info.fps)
