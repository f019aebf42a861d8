"""The system C compiler the project builds its small C parts with (the FMUs' front, the master's stepping kernel)."""

from __future__ import annotations

import os
import shutil


def compiler_name() -> str:
    """``$CC``, else ``cc``."""
    return os.environ.get("CC", "cc")


def find_c_compiler() -> str | None:
    """The C compiler's name if it is on PATH, else None."""
    name = compiler_name()
    return name if shutil.which(name) is not None else None


def missing_compiler() -> str:
    """Why :func:`find_c_compiler` found none, and what to do, as part of a sentence."""
    return f"'{compiler_name()}' is not on PATH (Debian/Ubuntu: apt-get install gcc)"
