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
