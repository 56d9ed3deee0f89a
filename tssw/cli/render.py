"""``tssw render``: edit a whole clip with one mode and encode the result (with its audio)."""

from __future__ import annotations

import sys
import threading

from tssw.cli._look import add_look_arguments, look_from_args
from tssw.cli._progress import ProgressBar
from tssw.errors import Cancelled


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render",
        help="edit a clip (expression, beauty, shape, makeup, replacement) and encode it",
        description="Edit every frame of a clip with one mode and write an H.264 MP4 with "
        "the input's audio. Landmarks are tracked once and cached.",
    )
    p.add_argument("input", help="input video, image, folder of images or pattern")
    p.add_argument("-o", "--output", required=True, help="output .mp4 (folder is created)")
    p.add_argument("-y", "--overwrite", action="store_true", help="replace the output if it exists")
    add_look_arguments(p)  # --preset, --mode and the mode and warper options
    p.add_argument("--landmarks", help="landmarks JSON of the input (default: track, cached)")
    p.add_argument("--range", dest="frame_range", help="frames A:B (end exclusive)")
    p.add_argument("--crf", type=int, default=18, help="x264 quality (18)")
    p.set_defaults(func=run)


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

    from tssw.modes import make_mode

    look = look_from_args(args).render_kwargs()
    # Built here (render would build the same) so its report (template check, fold guard,
    # retiming) can be printed with the render's stats.
    mode = make_mode(look.pop("mode"), **look.pop("params"))
    try:
        stats = render(
            args.input, args.output, mode, None,
            landmarks=args.landmarks, frame_range=args.frame_range, **look, progress=bar("render"),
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
    stats = {**getattr(mode, "report", dict)(), **stats}
    for text in stats.get("warnings", ()):
        print(f"tssw render: warning: {text}", file=sys.stderr)
    print(f"wrote {args.output}: {stats['frames']} frames ({stats['faces']} with a face) "
          f"at {stats['fps']:.1f} fps")  # fmt: skip
    if stats.get("track"):
        from tssw.pipeline import track_line

        print(track_line(stats["track"]))
    for note in stats.get("template_notes") or ():
        print(f"template: {note}")
    if stats.get("guard_note"):
        print(f"fold guard: {stats['guard_note']}")
    if stats.get("retime_note"):
        print(stats["retime_note"])
    return 0
