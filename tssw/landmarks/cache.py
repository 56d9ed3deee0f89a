"""The landmark cache: a clip's tracked landmarks kept as JSON, keyed by its whole content.

Entries live in ``$TSSW_CACHE`` or ``~/.cache/tssw/landmarks`` as ``<key>-<frames>.json``,
where the key is the BLAKE3 hash of the whole video file (of every frame file, in order,
for an image sequence). An entry is used only when it loads, belongs to the clip
(:meth:`~tssw.landmarks.sequence.LandmarkSequence.validate_for`) and records the same
key; anything else (damaged, truncated, another version, another clip) is deleted and the
clip is tracked again. ``tssw cache`` shows the folder, ``tssw cache clear`` empties it.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

PREFIX_LEN = 32  # hex digits of the key in the file name
#: What the tracker finds changes with this (2: each face fitted from five boxes): an entry
#: of another version is tracked again.
TRACK_VERSION = 2


def cache_dir() -> Path:
    """Folder of cached landmark files."""
    env = os.environ.get("TSSW_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "tssw" / "landmarks"


def source_key(path) -> str:
    """``blake3:<hex>`` of a video file, or of an image sequence's frame files in order."""
    import blake3

    from tssw.landmarks.sequence import file_hash
    from tssw.outputs import input_files
    from tssw.video.images import _natural_key

    p = os.fspath(path)
    if os.path.isfile(p):
        return file_hash(p)
    h = blake3.blake3()
    for f in sorted(input_files(p), key=lambda f: _natural_key(os.path.basename(f))):
        h.update(os.path.basename(f).encode() + b"\0" + file_hash(f).encode())
    return "blake3:" + h.hexdigest()


def entry_path(key: str, frame_count: int) -> Path:
    """Where the entry of a clip with content ``key`` and ``frame_count`` frames lives."""
    return cache_dir() / f"{key.split(':')[-1][:PREFIX_LEN]}-{int(frame_count)}.json"


def load(path, info, key: str):
    """The cached sequence of the clip at ``path`` (``info`` from its reader), or None.

    Any failure to load or to match deletes the entry: it is recomputed, never trusted.
    """
    from tssw.landmarks import io

    entry = entry_path(key, info.frame_count)
    if not entry.is_file():
        return None
    try:
        seq = io.load_json(str(entry), info, str(path))
        if seq.meta.get("cache_key") != key:
            raise ValueError("cache entry of another clip")
        if seq.meta.get("track_version") != TRACK_VERSION:
            raise ValueError("cache entry of another tracker version")
        return seq
    except Exception:  # noqa: BLE001 - a damaged entry of any kind is recomputed
        with contextlib.suppress(OSError):
            entry.unlink()
        return None


def store(seq, key: str) -> None:
    """Save ``seq`` as the entry of content ``key`` (a read-only home only skips it)."""
    from tssw.errors import TsswError
    from tssw.landmarks import io

    seq.meta["cache_key"] = key
    seq.meta["track_version"] = TRACK_VERSION
    try:
        entry = entry_path(key, len(seq))
        entry.parent.mkdir(parents=True, exist_ok=True)
        io.save_json(seq, str(entry))
    except (OSError, TsswError):
        pass
    finally:
        seq.meta.pop("cache_key", None)
        seq.meta.pop("track_version", None)


def entries() -> list[Path]:
    """The cache's entry files."""
    folder = cache_dir()
    if not folder.is_dir():
        return []
    # the editor's whole analyses (app.workers.analysis_cache) share the folder and key
    return sorted(p for p in folder.iterdir()
                  if p.name.endswith((".json", ".analysis.npz")) and p.is_file())  # fmt: skip


def clear() -> tuple[int, int]:
    """Delete every entry (and temporaries left in the folder); return (files, bytes)."""
    from tssw.outputs import clean_stale

    n = size = 0
    for p in entries():
        with contextlib.suppress(OSError):
            s = p.stat().st_size
            p.unlink()
            n, size = n + 1, size + s
    if cache_dir().is_dir():
        clean_stale(str(cache_dir()))
    return n, size
