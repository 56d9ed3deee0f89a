"""``tssw render``: edit a whole clip with one mode and encode the result (with its audio)."""

from __future__ import annotations

import sys
import threading

from tssw.cli._progress import ProgressBar
from tssw.errors import Cancelled
from tssw.modes import MODE_NAMES
from tssw.pipeline import DEFAULT_METHOD, METHODS
from tssw.warp import DEFAULT_BETA


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render",
        help="edit a clip (expression, beauty, makeup, replacement) and encode it",
        description="Edit every frame of a clip with one mode and write an H.264 MP4 with "
        "the input's audio. Landmarks are tracked once and cached.",
    )
    p.add_argument("input", help="input video, image, folder of images or pattern")
    p.add_argument("-o", "--output", required=True, help="output .mp4 (folder is created)")
    p.add_argument("-y", "--overwrite", action="store_true", help="replace the output if it exists")
    p.add_argument("--mode", required=True, choices=MODE_NAMES)
    p.add_argument("--c", type=float, default=1.3, help="expression factor in (0, 3] (1.3)")
    p.add_argument("--neutral", type=int, help="neutral frame (expression, beauty)")
    p.add_argument("--strength", type=float, default=1.0, help="beauty strength in [0, 1]")
    p.add_argument("--sex", choices=("F", "M", "any"), default="F", help="beauty subset")
    p.add_argument("--training-set", help="beauty: own shapes .npz (shapes, scores)")
    p.add_argument("--template", help="makeup template photo (omit: skin smoothing only)")
    p.add_argument("--detail", type=float, default=0.8, help="makeup detail weight [0, 1]")
    p.add_argument("--colour", type=float, default=0.6, help="makeup colour weight [0, 1]")
    p.add_argument("--smooth", type=float, default=0.7, help="skin smoothing [0, 1]")
    p.add_argument("--source", help="replacement: the clip whose face is used")
    p.add_argument("--offset", type=int, help="replacement: fixed source offset (no DTW)")
    p.add_argument("--alpha", type=float, default=0.8, help="TSSW smoothness (0.8)")
    p.add_argument(
        "--beta", type=float, default=DEFAULT_BETA, help=f"TSSW feature weight ({DEFAULT_BETA:g})"
    )
    p.add_argument(
        "--method", choices=list(METHODS), default=DEFAULT_METHOD, metavar="METHOD",
        help="how frames are warped (default %(default)s): "
        + "; ".join(f"{k}: {v}" for k, v in METHODS.items()),
    )  # fmt: skip
    p.add_argument("--landmarks", help="landmarks JSON of the input (default: track, cached)")
    p.add_argument("--range", dest="frame_range", help="frames A:B (end exclusive)")
    p.add_argument("--crf", type=int, default=18, help="x264 quality (18)")
    p.set_defaults(func=run)


def mode_params(args) -> dict:
    """The keyword parameters of the chosen mode from the parsed arguments."""
    if args.mode == "expression":
        return {"c": args.c, "neutral": args.neutral}
    if args.mode == "beauty":
        return {"strength": args.strength, "sex": args.sex, "neutral": args.neutral,
                "training_set": args.training_set}  # fmt: skip
    if args.mode == "makeup":
        return {"template": args.template, "detail": args.detail, "colour": args.colour,
                "smooth": args.smooth}  # fmt: skip
    if not args.source:
        raise ValueError("--mode replacement needs --source VIDEO")
    return {"source": args.source, "offset": args.offset}


def run(args) -> int:
    from tssw.pipeline import render

    cancel = threading.Event()
    bars: dict = {}

    def bar(label):
        def update(done, total):
            if label not in bars:
                for other in [k for k in bars if k != label]:
                    bars.pop(other).close()  # the previous stage ended: its own time
                bars[label] = ProgressBar(total, label)
            bars[label].update(done, total)

        return update

    try:
        stats = render(
            args.input, args.output, args.mode, mode_params(args),
            landmarks=args.landmarks, method=args.method, alpha=args.alpha, beta=args.beta,
            frame_range=args.frame_range, progress=bar("render"),
            landmark_progress=bar("landmarks"), cancel=cancel, crf=args.crf,
            overwrite=args.overwrite,
        )  # fmt: skip
    except KeyboardInterrupt:
        cancel.set()
        raise
    except Cancelled:
        return 130
    finally:
        for b in bars.values():
            b.close()
    for text in stats.get("warnings", ()):
        print(f"tssw render: warning: {text}", file=sys.stderr)
    print(f"wrote {args.output}: {stats['frames']} frames ({stats['faces']} with a face) "
          f"at {stats['fps']:.1f} fps")  # fmt: skip
    tr = stats.get("track") or {}
    if tr:
        print(f"face track: {tr['detected']} frames detected, {tr['bridged']} bridged, "
              f"{tr['faded']} faded, {tr['lost']} without a face")  # fmt: skip
    return 0
