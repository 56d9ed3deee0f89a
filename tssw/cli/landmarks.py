"""``tssw landmarks VIDEO -o landmarks.json``: track the face's 68 landmarks in every frame."""

from __future__ import annotations

import sys

from tssw.errors import TsswError


def register(subparsers) -> None:
    """Add the ``landmarks`` sub-command."""
    p = subparsers.add_parser(
        "landmarks",
        help="track face landmarks through a video",
        description="Detect the face (dlib HOG) and track its 68 iBUG landmarks through "
        "every frame, with 7 forehead points; frames without the face are kept as missing. "
        "Writes versioned JSON (or CSV when the output ends in .csv).",
    )
    p.add_argument("video", help="video file, image, folder of images or pattern")
    p.add_argument("-o", "--output", required=True, help="output .json (or .csv) file")
    p.add_argument("-y", "--overwrite", action="store_true", help="replace the output if it exists")
    p.add_argument(
        "--every", type=int, default=30, metavar="N", help="run the detector every N frames"
    )
    p.add_argument(
        "--track", type=int, default=0, metavar="K", help="face track to keep (0 = largest)"
    )
    p.add_argument(
        "--one-euro",
        action="store_true",
        help="smooth the points with a One Euro filter (off: TSSW smooths the warp itself)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    """Track, then write the output atomically; exit 0, or 1 with a message."""
    from tssw.cli._progress import ProgressBar
    from tssw.landmarks.io import save_csv, save_json
    from tssw.landmarks.pipeline import track_video
    from tssw.outputs import check_output

    if args.every < 1:
        raise ValueError(f"--every must be at least 1, got {args.every}")
    if args.track < 0:
        raise ValueError(f"--track must be 0 or more, got {args.track}")
    # Up front, before minutes of tracking: never an input frame, never an existing file
    # without --overwrite, a .json/.csv name in a writable folder.
    out = check_output(args.output, "landmarks", inputs=[args.video], overwrite=args.overwrite)
    bar = None if args.quiet else ProgressBar(None, label="landmarks")
    try:
        seq = track_video(
            args.video,
            every=args.every,
            track=args.track,
            one_euro={"min_cutoff": 1.0, "beta": 0.05} if args.one_euro else None,
            progress=bar.update if bar else None,
        )
    except BaseException:
        if bar and bar.done:
            bar.stream.write("\n")  # end the bar's line before main() prints the message
        raise
    if bar:
        bar.close()
    seen = seq.meta.get("tracks_seen", [])
    if args.track > 0 and args.track not in seen:  # nothing would be written but misses
        found = ", ".join(map(str, seen)) if seen else "none (no face was found)"
        raise TsswError(f"track {args.track} does not exist in {args.video}; tracks found: {found}")
    (save_csv if out.lower().endswith(".csv") else save_json)(seq, out)
    print(summary(seq, args.output, args.track), file=sys.stderr)
    return 0


def summary(seq, name: str, track: int = 0, low: float = 0.5) -> str:
    """One line per clip: frames with the face, lost, re-acquisitions, cuts, and frames
    where some point's confidence is below ``low`` (a covered part of the face)."""
    found = seq.found
    n_found = int(found.sum())
    low_frames = int(((seq.point_confidence < low).any(axis=1) & found).sum())
    cuts = ", ".join(str(k) for k in seq.cuts[:10]) + (" ..." if len(seq.cuts) > 10 else "")
    from tssw.temporal import plan_track

    fps = float(seq.video.fps) if getattr(seq, "video", None) and seq.video.fps else 25.0
    plan = plan_track(found, fps, seq.cuts).report(found)
    return (
        f"{name}: {len(seq)} frames, face in {n_found} ({len(seq) - n_found} without), "
        f"track {track}, {seq.meta.get('reacquisitions', 0)} re-acquisitions, "
        f"{len(seq.cuts)} cuts{f' (at {cuts})' if seq.cuts else ''}, "
        f"{low_frames} frames with low-confidence points, "
        f"{seq.meta.get('detections')} detector runs; the render bridges {plan['bridged']}, "
        f"fades {plan['faded']} and leaves {plan['lost']} without a face"
    )
