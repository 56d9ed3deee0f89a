"""``tssw cache``: where the landmark cache lives and how big it is; ``tssw cache clear``."""

from __future__ import annotations


def register(subparsers) -> None:
    """Add the ``cache`` sub-command."""
    p = subparsers.add_parser(
        "cache",
        help="show or clear the landmark cache",
        description="Landmarks tracked by `tssw render` are cached per clip (keyed by a "
        "hash of the whole file) in $TSSW_CACHE or ~/.cache/tssw/landmarks. Without an "
        "action, print the folder, its entries and their size.",
    )
    p.add_argument("action", nargs="?", choices=("show", "clear"), default="show")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the cache folder and size, or delete its entries."""
    from tssw.landmarks import cache

    folder = cache.cache_dir()
    if args.action == "clear":
        n, size = cache.clear()
        print(f"{folder}: removed {n} cached landmark files ({size / 1e6:.1f} MB)")
        return 0
    files = cache.entries()
    size = sum(p.stat().st_size for p in files)
    print(f"{folder}: {len(files)} cached landmark files, {size / 1e6:.1f} MB")
    return 0
