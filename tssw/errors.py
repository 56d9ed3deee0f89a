"""Errors the engine raises for bad input; the CLI and the editor show their message."""


class TsswError(Exception):
    """Base class: the message is meant for the user and names the problem."""


class VideoError(TsswError):
    """A video could not be opened, decoded or written."""


class LandmarkError(TsswError):
    """Landmarks are missing, malformed or belong to another video."""


class Cancelled(TsswError):
    """Long work was cancelled by the user; partial outputs were removed."""


class OutputError(TsswError):
    """An output cannot or may not be written (exists, is an input, bad name or folder)."""


def location(parts) -> str:
    """A validation error's location (``("frames", 3, "points")``) as one printable line.

    The keys come from the user's file, so a key holding a newline or a control character
    is shown escaped: every message stays one line.
    """
    return ".".join(
        str(p) if str(p).isprintable() else repr(str(p))[1:-1] for p in parts if p != "__root__"
    )
