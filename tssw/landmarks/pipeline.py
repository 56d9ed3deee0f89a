"""Track a whole video into a :class:`LandmarkSequence` (what ``tssw landmarks`` runs)."""

from __future__ import annotations

from collections.abc import Callable

from tssw.landmarks.detector import DlibDetector
from tssw.landmarks.sequence import LandmarkSequence, VideoIdentity
from tssw.landmarks.tracker import FaceTracker


def track_video(
    path: str,
    every: int = 30,
    track: int | None = None,
    one_euro: dict | None = None,
    detector: DlibDetector | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    cancel=None,
) -> LandmarkSequence:
    """Detect and track the face of ``path`` in every frame, with forehead points.

    Parameters
    ----------
    path : str
        Anything :func:`tssw.video.open_video` reads.
    every, track : see :class:`FaceTracker`
    one_euro : dict or None
        One Euro filter settings (``min_cutoff``, ``beta``, ``d_cutoff``); None = raw fits.
    progress, cancel : see :meth:`FaceTracker.track`

    Returns
    -------
    LandmarkSequence with points, confidence, per-point confidence, track ids, shot cuts
    and auto-placed forehead points (placed on the first frame with a face, moved by the
    smoothed head pose); ``meta`` counts detections, re-acquisitions and identity checks.

    Raises
    ------
    VideoError for unreadable input, Cancelled when cancelled, LandmarkError when the
    decoded frames disagree with the video's frame count.
    """
    from tssw.video import open_video

    with open_video(path) as reader:
        info = reader.info
        fps = float(info.fps) if info.fps else 25.0
        tracker = FaceTracker(
            detector, every=every, track=track, filter=one_euro and dict(one_euro), fps=fps
        )
        video = VideoIdentity.from_info(info, path)
        seen: set = set()  # every track id the tracker had (to say which exist)
        results = _noting(
            tracker.track(reader, progress=progress, cancel=cancel, total=info.frame_count), seen
        )
        meta = {
            "tool": "tssw landmarks",
            "detector": "dlib HOG frontal + shape_predictor_68_face_landmarks",
            "identity": "dlib_face_recognition_resnet_model_v1",
            "every": every,
            "track": 0 if track is None else track,
            "one_euro": one_euro,
        }
        seq = LandmarkSequence.from_results(video, results, meta)
    st = tracker.stats
    seq.meta["detections"] = st["detections"]
    seq.meta["frames_without_face"] = st["lost_frames"]
    seq.meta["fine_searches"] = st["fine_searches"]
    seq.meta["reacquisitions"] = st["reacquisitions"]
    seq.meta["identity_checks"] = st["descriptors"]
    seq.meta["refused_other_faces"] = st["refused"]
    seq.refresh_forehead()
    seq.meta["tracks_seen"] = sorted(seen)
    return seq


def _noting(results, seen: set):
    """Pass the tracker's results on, collecting the ids of every face track in ``seen``."""
    for r in results:
        seen.update(int(k) for k in (getattr(r, "faces", None) or {}))
        yield r
