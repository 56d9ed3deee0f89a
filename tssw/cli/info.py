"""``tssw info VIDEO``: print a video's metadata (true frame count, exact rate, audio)."""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add the ``info`` sub-command."""
    p = subparsers.add_parser(
        "info",
        help="print a video's metadata",
        description="Print size, exact frame rate, true frame count (found by decoding), "
        "duration, rotation and audio of a video, still image or image sequence.",
    )
    p.add_argument(
        "video", help="video file, image, folder of images or pattern like img_%%04d.png"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the metadata of ``args.video``; VideoError reaches main() as a message."""
    from tssw.video import open_video

    with open_video(args.video) as reader:
        info = reader.info
    if args.json:
        print(info.to_json())
        return 0
    rate = f"{info.fps.numerator}/{info.fps.denominator}" if info.fps.denominator != 1 else ""
    fps = f"{float(info.fps):.3f} fps" + (f" ({rate})" if rate else "")
    if info.variable_frame_rate:
        fps += ", variable (mean)"
    header = info.header_frame_count
    count = f"{info.frame_count}"
    if not info.is_still and header != info.frame_count:
        count += f" (container says {header})" if header else " (container gives none)"
    rows = [
        ("file", info.path),
        ("format", f"{info.container}, video {info.video_codec}"),
        (
            "size",
            f"{info.width}x{info.height}"
            + (f", rotated {info.rotation}°" if info.rotation else ""),
        ),
        ("frame rate", fps),
        ("frames", count),
        ("duration", f"{info.duration:.3f} s"),
        ("audio", info.audio_codec if info.has_audio else "none"),
    ]
    if info.is_still:
        rows.append(("still", "image" if info.frame_count == 1 else "image sequence"))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        sys.stdout.write(f"{key:<{width}}  {value}\n")
    return 0
