"""The ``tssw`` command line.

Each subcommand lives in its own module in this package and exposes
``register(subparsers)``, which adds an ``argparse`` sub-parser whose ``func``
default takes the parsed namespace and returns an exit code. Modules are found
by name, so adding a command never edits this file.

Exit codes (for scripts): 0 success, 1 failure (bad input, a message was
printed), 2 usage error, 130 cancelled by Ctrl-C, 143 stopped by SIGTERM. Either way
nothing half-written is left behind (see :mod:`tssw.outputs`).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys

from tssw.errors import TsswError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_CANCELLED = 130
EXIT_TERMINATED = 143


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand module of this package."""
    parser = argparse.ArgumentParser(
        prog="tssw", description="Video face editing with temporal-spatial-smooth warping."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    from tssw import outputs

    previous = outputs.handle_signals()
    command = "tssw"
    try:
        parser = build_parser()  # imports every command: Ctrl-C here is a cancel too
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_USAGE
        command = f"tssw {args.command}"
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return _stopped(outputs)
    except (TsswError, ValueError, OSError) as exc:
        if outputs.signalled():  # the error is what a Ctrl-C/SIGTERM did inside a library
            return _stopped(outputs)
        text = outputs.describe_os_error(exc) if _bare_os_error(exc) else str(exc)
        print(f"{command}: error: {text}", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        outputs.discard_all()
        outputs.restore_signals(previous)


def _bare_os_error(exc) -> bool:
    """An OSError whose text needs :func:`tssw.outputs.describe_os_error` (disk full...)."""
    plain = (FileNotFoundError, PermissionError, IsADirectoryError)
    return isinstance(exc, OSError) and not isinstance(exc, plain + (TsswError,))


def _stopped(outputs) -> int:
    if outputs.signalled() == signal.SIGTERM:
        print("\nterminated; nothing was written", file=sys.stderr)
        return EXIT_TERMINATED
    print("\ncancelled", file=sys.stderr)
    return EXIT_CANCELLED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
