"""Say which system libraries the editor's Qt needs and are missing, and how to get them.

Run as ``python -m tests.check_system``; exits 1 with an ``apt-get`` line when something is
missing, so a fresh machine gets a clear message instead of a Qt plugin traceback.
"""

from __future__ import annotations

import ctypes.util
import sys

# Libraries PySide6's xcb/offscreen platform plugins and QtGui load at start-up, with the
# Debian package that ships each.
NEEDED = {
    "GL": "libgl1",
    "EGL": "libegl1",
    "xkbcommon": "libxkbcommon0",
    "fontconfig": "libfontconfig1",
    "dbus-1": "libdbus-1-3",
    "glib-2.0": "libglib2.0-0",
}


def missing_libraries() -> dict[str, str]:
    """Return ``{library: debian_package}`` for each needed library not found."""
    return {lib: pkg for lib, pkg in NEEDED.items() if ctypes.util.find_library(lib) is None}


def main() -> int:
    missing = missing_libraries()
    if not missing:
        print("system libraries for Qt: all present")
        return 0
    pkgs = " ".join(sorted(set(missing.values())))
    print(
        "missing system libraries for Qt: " + ", ".join(sorted(missing)) + "\n"
        f"install them with:  sudo apt-get update && sudo apt-get install -y {pkgs}",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
