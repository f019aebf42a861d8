"""Where the project keeps its built FMUs and its sources.

Reading (``run``, ``validate``, ``sweep``, ``bench``, ``other-tools`` without ``--fmu-dir``): the first of

1. ``$TRAS_COSIM_ARTIFACTS``, if set;
2. ``artifacts/`` in the working directory, if it exists (a checkout's root);
3. the FMUs shipped with the package: ``cosim/artifacts/`` in an installed wheel (``setup.py`` copies the
   released ``artifacts/`` there), the checkout's ``artifacts/`` in an editable install.

Writing (``build`` and ``crosscheck`` without ``--dest``) never goes into an installed package: the first
of ``$TRAS_COSIM_ARTIFACTS``, ``artifacts/`` in the working directory if it exists, the checkout's
``artifacts/`` in an editable install, else the user cache ``$XDG_CACHE_HOME/tras-cosim/artifacts``
(``~/.cache/tras-cosim/artifacts`` by default). FMUs built into the cache are not read unless asked for
(``--fmu-dir`` or ``$TRAS_COSIM_ARTIFACTS``): the released ones stay the default.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
PROJECT_ROOT = PACKAGE_DIR.parent
"""The checkout's root when the package runs from a clone (editable install); site-packages when installed."""
ARTIFACTS_ENV = "TRAS_COSIM_ARTIFACTS"
PACKAGED_ARTIFACTS = PACKAGE_DIR / "artifacts"
"""The released FMUs and SSP inside an installed wheel (absent in a checkout)."""

LOOKUP_HELP = f"${ARTIFACTS_ENV}, else ./artifacts, else the FMUs shipped with the package"
"""The reading order, as the command line's help texts say it."""
BUILD_HELP = (f"${ARTIFACTS_ENV}, else ./artifacts if it exists, else the checkout's artifacts/ (editable "
              "install), else the user cache $XDG_CACHE_HOME/tras-cosim/artifacts; never the installed package")
"""The writing order, as the command line's help texts say it."""


def checkout_root() -> Path | None:
    """The source checkout the package runs from (an editable install), ``None`` for an installed wheel."""
    if PACKAGED_ARTIFACTS.is_dir() or not (PROJECT_ROOT / "pyproject.toml").is_file():
        return None
    return PROJECT_ROOT


def packaged_artifacts_dir() -> Path:
    """The FMUs that ship with the package: ``cosim/artifacts`` in a wheel, else the checkout's ``artifacts/``."""
    return PACKAGED_ARTIFACTS if checkout_root() is None else PROJECT_ROOT / "artifacts"


def _chosen_dir() -> Path | None:
    """The user's folder, read and written alike: ``$TRAS_COSIM_ARTIFACTS`` if set, else ``./artifacts`` if
    it exists, else ``None``."""
    if ARTIFACTS_ENV in os.environ:
        return Path(os.environ[ARTIFACTS_ENV]).resolve()
    cwd_artifacts = Path.cwd() / "artifacts"
    return cwd_artifacts if cwd_artifacts.is_dir() else None


def artifacts_dir() -> Path:
    """The folder the FMUs are read from: ``$TRAS_COSIM_ARTIFACTS``, else ``./artifacts``, else the packaged
    ones (this module's docstring)."""
    return _chosen_dir() or packaged_artifacts_dir()


def cache_root() -> Path:
    """The project's user cache: ``$XDG_CACHE_HOME/tras-cosim``, ``~/.cache/tras-cosim`` if the variable is unset."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tras-cosim"


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/tras-cosim/artifacts``, ``~/.cache/tras-cosim/artifacts`` if the variable is unset."""
    return cache_root() / "artifacts"


def build_dir() -> Path:
    """The folder builds write to by default, never inside an installed package (this module's docstring)."""
    root = checkout_root()
    return _chosen_dir() or (root / "artifacts" if root is not None else user_cache_dir())
